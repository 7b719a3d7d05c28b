# A signal chain split over two processes: the source and the statistics run in
# process "ground", the gain in process "payload"; edges between them travel over
# zenoh, edges inside a process stay in memory. Same metrics as demo-one-process.yaml.
name: demo-two-process
clock: realtime
seed: 7
duration_s: "${duration_s}"
vars:
  duration_s: 2.0
  rate_hz: 200.0
blocks:
  - {name: source, type: SineSource, process: ground,
     params: {rate_hz: "${rate_hz}", freq_hz: 3.0, noise_std: 0.1}}
  - {name: gain, type: Gain, process: payload, params: {k: 2.5}}
  - {name: stats, type: SignalStats, process: ground, params: {prefix: out}}
connections:
  - {from: source.out, to: gain.inp}
  - {from: gain.out, to: stats.inp}
