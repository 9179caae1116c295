# The CubeSpec fine steering mirror (KU Leuven, nonlinearbenchmark.org; CC BY 4.0): 3 piezo
# voltages to 3 displacements, orthogonal random-phase multisines (2 realisations x 3
# experiments, 2 periods of 8192 samples at 6.4 kHz). The run estimates the MIMO FRF, takes the
# channel y1/u1 (negative static gain, modes at 641, 815 and 1003 Hz), identifies it, tunes a PID
# on the model and on the measured channel together, checks it on the data and writes the
# report. The data are the repository's test data (tests/data/measured/fsm, SOURCE.md there), not bundled:
# this problem runs from a source checkout.
schema: optnano.problem/1
name: fsm
title: CubeSpec fine steering mirror, channel y1/u1, from its measured time series
description: >
  One command from the lab's time series to a controller checked on the measured FRF: the
  orthogonal-experiment estimate (G = Y U^-1 per line and block), a three-mode model with a
  delay fitted to 1.1 kHz, a PID at 6.4 kHz tuned on the model and on the data to 3 kHz as one
  multi-model problem, the loop on the data beside the model's in the report.

facts:
  data:
    source: {value: "github.com/merijnfloren/fsm-benchmark-data data/u_100mV_train.npy, y_100mV_train.npy", unit: "", source: "tests/data/measured/fsm/SOURCE.md"}
    sample_rate_hz: {value: 6400.0, unit: Hz, source: "tests/data/measured/fsm/SOURCE.md (fs in each .npz)"}
    period_samples: {value: 8192, unit: "1", source: "tests/data/measured/fsm/SOURCE.md"}

plant:
  type: measured
  poles_at_zero: {value: 0, unit: "1", source: "a mirror on flexures: a static gain, no pole at s = 0 (its FRF is flat below the 641 Hz mode)"}

frf:
  estimate:
    files: [../../tests/data/measured/fsm/r1_e1.npz, ../../tests/data/measured/fsm/r1_e2.npz,
            ../../tests/data/measured/fsm/r1_e3.npz, ../../tests/data/measured/fsm/r2_e1.npz,
            ../../tests/data/measured/fsm/r2_e2.npz, ../../tests/data/measured/fsm/r2_e3.npz]
    input: [u:0, u:1, u:2]
    output: [y:0, y:1, y:2]
    channel: y1/u1
    period: 8192
    transient_periods: 0
    units: m per V

identify: {model: "modes:3+delay", fmax_hz: 1100.0}

tune:
  structure: pid
  gm_db: {value: 6.0, unit: dB, source: "assumed: a common minimum"}
  pm_deg: {value: 45.0, unit: deg, source: "assumed: a common minimum"}
  ts_s: {value: 1.5625e-4, unit: s, source: "the data's 6.4 kHz sample rate (facts.data.sample_rate_hz)"}
  objective: max-crossover
  plants: [identified, measured]
  sensor_noise_rms: {value: 1.32e-8, unit: m, source: "the output y1's period-to-period spread in the six records (median of 5.5e-9 to 7.1e-8 m rms; the sensor's noise and any disturbance together)"}
  command_range: {value: 0.512, unit: V, source: "the largest input u1 in the records (0.512 V peak, r1_e1.npz): the piezo amplifier's own range is not in the data set, so this is a range it certainly has"}

export: {formats: [c, json], name: fsm_pid}
