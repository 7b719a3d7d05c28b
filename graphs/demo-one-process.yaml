# The signal chain of demo-two-process.yaml in one process, in virtual time.
name: demo-one-process
clock: virtual
seed: 7
duration_s: "${duration_s}"
vars:
  duration_s: 2.0
  rate_hz: 200.0
blocks:
  - {name: source, type: SineSource,
     params: {rate_hz: "${rate_hz}", freq_hz: 3.0, noise_std: 0.1}}
  - {name: gain, type: Gain, params: {k: 2.5}}
  - {name: stats, type: SignalStats, params: {prefix: out}}
connections:
  - {from: source.out, to: gain.inp}
  - {from: gain.out, to: stats.inp}
