"""The linear-systems core shared by the tuner, the simulator, the MPC and the reports.

Sampled (zero-order-hold) plants, SISO and MIMO state space, discretisation, loop responses,
margins and verification live here, outside any one consumer, so that the loop a report plots is
the loop the tuner verified and the loop the simulator runs.
"""
