# The LSB250 lab linear stage (KU Leuven MECO, lc_toolbox; LGPL-3.0 data): the amplifier's input
# voltage to the driven carriage's encoder, a free mass (two carriages coupled: an anti-resonance
# at 11.8 Hz and a resonance at 13.6 Hz), excited by a full random-phase multisine of 100 lines
# (0.2 to 20 Hz, 20 periods of 4999 samples at 1 kHz), two realisations.
# The run estimates the FRF from the raw time series, identifies a model, tunes a PID on the
# model and on the measured FRF together, checks it on the data and writes the report.
# The data are the repository's test data (tests/data/measured/lsb250, SOURCE.md there), not
# bundled: this problem runs from a source checkout.
schema: optnano.problem/1
name: lsb250
title: LSB250 linear stage, from its measured time series (lc_toolbox)
description: >
  One command from the lab's time series to a controller checked on the measured FRF: the
  periodic estimate of two realisations (per-period DFT, the samples before the first whole
  period dropped), a modal model with a rigid body and a delay fitted above the friction band,
  a PID at the stage's 1 kHz tuned on the model and on the data as one multi-model problem, the
  loop on the data beside the model's in the report.

facts:
  data:
    source: {value: "github.com/meco-group/lc_toolbox Examples/Standalone/LAB_LSB250/exp1.mat, exp2.mat", unit: "", source: "tests/data/measured/lsb250/SOURCE.md"}
    sample_rate_hz: {value: 1000.0, unit: Hz, source: "the records' time raster X.Data (1 ms steps; SOURCE.md)"}
    period_samples: {value: 4999, unit: "1", source: "the input repeats at a 4999-sample lag to 8e-13 V (SOURCE.md)"}
    friction_band: {value: "below 2 Hz the realisations differ by up to 2x (stick-slip)", unit: "", source: "docs/measured-data.md, the third system"}

plant:
  type: measured
  poles_at_zero: {value: 1, unit: "1", source: "a mass on guides with viscous friction: one pole at s = 0 and a friction pole (the identified modes:1+rigid term; -40 dB/dec from 2 to 10 Hz is above the friction pole)"}

frf:
  estimate:
    files: [../../tests/data/measured/lsb250/exp1.mat, ../../tests/data/measured/lsb250/exp2.mat]
    input: "input (V)"
    output: "enc1 (mm)"
    fs_hz: 1000.0
    period: 4999
    transient_periods: 1
    leftover: start
    sampled: true
    units: mm per V

identify: {model: "modes:1+rigid+delay", fmin_hz: 1.9}

tune:
  structure: pid
  gm_db: {value: 6.0, unit: dB, source: "assumed: a common minimum"}
  pm_deg: {value: 45.0, unit: deg, source: "assumed: a common minimum"}
  ts_s: {value: 1.0e-3, unit: s, source: "the stage's 1 kHz sample rate (facts.data.sample_rate_hz)"}
  objective: max-crossover
  plants: [identified, measured]
  sensor_quantisation: {value: 3.125e-4, unit: mm, source: "enc1's step read from the data: the smallest difference between its recorded values in exp1.mat (0.3125 um)"}
  command_range: {value: 0.5, unit: V, source: "the largest input the stage was driven with in these records (input (V) peak 0.5 V, exp1.mat): the amplifier's own range is not in the data set, so this is a range it certainly has"}

export: {formats: [c, json], name: lsb250_pid}
