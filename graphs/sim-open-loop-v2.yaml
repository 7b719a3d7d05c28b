# sim-open-loop.yaml on perception v2: the simulator's events, in windows of window_ms,
# go to the event star tracker (hot pixels, stars, association and its Kalman filter, one
# update per event; docs/perception.md), scored against the simulator's ground truth
# without the jitter (as sim-open-loop.yaml scores the paper's chain).
name: sim-open-loop-v2
clock: virtual
seed: "${seed}"
duration_s: "${duration_s}"
vars:
  trajectory: {default: circle, choices: [linear, square, circle, none], doc: "paper Table 3"}
  noise: {default: 1.0e-8, min: 0, doc: "paper noise level (0, 1e-9 .. 1e-6)"}
  duration_s: {default: 20.0, min: 0, doc: "graph time to simulate"}
  seed: {default: 1, doc: "random seed"}
  ra_deg: {default: 30.0, doc: "boresight right ascension (deg)"}
  dec_deg: {default: 30.0, doc: "boresight declination (deg)"}
  window_ms: {default: 100.0, doc: "how often an estimate is made (ms): the tracker works per event"}
blocks:
  - {name: pointing, type: PointingDisturbance, params: {trajectory: "${trajectory}", noise: "${noise}"}}
  - {name: camera, type: EventCameraSim, params: {ra_deg: "${ra_deg}", dec_deg: "${dec_deg}"}}
  - {name: batcher, type: Batcher, params: {window_ms: "${window_ms}"}}
  # the estimates trail a slow drift by 42 ms on the simulated sensor: a ground
  # calibration (`ultrafine calibrate latency`, docs/perception.md#latency-calibration)
  - {name: tracker, type: EventStarTracker, params: {latency_ms: 42.0, origin_after_s: 0.5}}
  - {name: evaluation, type: OpenLoopEvaluation, params: {truth_kind: nominal, skip_s: 0.5}}
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: batcher.packets}
  - {from: batcher.events, to: tracker.events}
  - {from: tracker.state, to: evaluation.estimate}
  - {from: camera.truth, to: evaluation.truth}
