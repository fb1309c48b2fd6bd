# what is wrong: NaN pulse force, fault value and block end (were rejected later, without file or line)
# expect: disturbances.pulses[0].force_n | 8 | finite number
# expect: disturbances.acceleration.blocks[0].end_s | 10 | finite number
# expect: faults[0].value | 12 | finite number
kind: scenario
name: nan
disturbances:
  pulses: [{start_s: 1.0, force_n: .nan}]
  acceleration:
    blocks: [{start_s: 2.0, end_s: .nan, value_m_s2: 1.0}]
faults:
  - {sensor: force, kind: gain, value: .nan}
