# A motor bench with a flexible coupling (KU Leuven / Hori-Fujimoto Lab, FdiTools; MIT): the
# motor's q-axis current to its angle, a free rotor with an anti-resonance at 53 Hz and a
# resonance at 77 Hz, excited by a Schroeder multisine (20 periods of 2500 samples at 2.5 kHz).
# The run estimates the FRF from the raw time series, identifies a model, tunes a PID on the
# model and on the measured FRF together, checks it on the data and writes the report.
# The data are the repository's test data (tests/data/measured/motor_bench, SOURCE.md there), not bundled:
# this problem runs from a source checkout.
schema: optnano.problem/1
name: motor-bench
title: Motor bench with flexible coupling, from its measured time series (FdiTools)
description: >
  One command from the lab's time series to a controller checked on the measured FRF: the
  periodic estimate (per-period DFT, the first period dropped), a modal model with a rigid body
  and a delay, a PID at the bench's 2.5 kHz tuned on the model and on the data as one
  multi-model problem (the model completes the data's Nyquist count), the loop on the data
  beside the model's in the report.

facts:
  data:
    source: {value: "github.com/HoriFujimotoLab/FdiTools Examples/private/MultisineTypeA.mat", unit: "", source: "tests/data/measured/motor_bench/SOURCE.md"}
    sample_rate_hz: {value: 2500.0, unit: Hz, source: "FdiTools Step_2 script (fs = 2500 Hz)"}
    period_samples: {value: 2500, unit: "1", source: "FdiTools Step_2 script (N = 2500 samples per period)"}
    friction_pole: {value: "one pole at s = 0 and a viscous pole near 2.3 Hz", unit: "", source: "docs/loop-on-data.md: modes:auto+delay on this data (rigid pole 2.32 Hz), agreeing with an independent scipy fit"}

plant:
  type: measured
  poles_at_zero: {value: 1, unit: "1", source: "a free rotor with viscous friction: one pole at s = 0 (facts.data.friction_pole)"}

frf:
  estimate:
    files: [../../tests/data/measured/motor_bench/MultisineTypeA.mat]
    input: iq_adx
    output: theta_mx
    fs_hz: 2500.0
    period: 2500
    transient_periods: 1
    units: rad per A

identify: {model: "modes:1+rigid+delay"}

tune:
  structure: pid
  gm_db: {value: 6.0, unit: dB, source: "assumed: a common minimum"}
  pm_deg: {value: 45.0, unit: deg, source: "assumed: a common minimum"}
  ts_s: {value: 4.0e-4, unit: s, source: "the bench's 2.5 kHz sample rate (facts.data.sample_rate_hz)"}
  objective: max-crossover
  plants: [identified, measured]
  sensor_quantisation: {value: 5.992e-6, unit: rad, source: "the motor encoder's step read from the data: theta_mx lies on a lattice of 2 pi / 2^20 rad (a 20-bit encoder; MultisineTypeA.mat, every sample within 0.12 steps of it, the rest the file's 1e-6 rounding)"}
  command_range: {value: 13.94, unit: A, source: "the largest current the bench was driven with in this record (iq_refx peak, MultisineTypeA.mat): the drive's own limit is not in the data set, so this is a range it certainly has"}

export: {formats: [c, json], name: motor_pid}
