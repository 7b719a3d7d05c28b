# The paper's 10 Hz open-loop configuration on the simulator of sim-events.yaml:
# 100 ms batches -> hot-pixel masking -> median filter -> star detection -> tracker
# -> Kalman filter, scored against the simulator's ground truth.
name: sim-open-loop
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
  window_ms: {default: 100.0, doc: "batch window (the paper: 100 ms)"}
blocks:
  - {name: pointing, type: PointingDisturbance, params: {trajectory: "${trajectory}", noise: "${noise}"}}
  - {name: camera, type: EventCameraSim, params: {ra_deg: "${ra_deg}", dec_deg: "${dec_deg}"}}
  - {name: perception, graph: parts/perception.yaml, params: {window_ms: "${window_ms}", latency_ms: 42.0}}  # batcher .. tracker
  # the estimates trail a slow drift by 42 ms on the simulated sensor (its photoreceptor is
  # slow in the dark): a ground calibration, `ultrafine calibrate latency` on square runs of
  # other seeds (docs/perception.md#latency-calibration)
  - {name: kalman, type: TranslationKalmanFilter}
  # 10 Hz + Kalman filter recovers the low-frequency motion (paper 4.3): scored without jitter
  - {name: evaluation, type: OpenLoopEvaluation, params: {truth_kind: nominal, skip_s: 0.5}}
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: perception.packets}
  - {from: perception.estimate, to: kalman.measurement}
  - {from: kalman.state, to: evaluation.estimate}
  - {from: camera.truth, to: evaluation.truth}
