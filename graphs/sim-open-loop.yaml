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
  - {name: batcher, type: Batcher, params: {window_ms: "${window_ms}"}}
  - {name: hot_pixels, type: HotPixelFilter}
  - {name: median, type: MedianFilter}
  - {name: detector, type: StarDetector}
  # the estimates trail a slow drift by 42 ms on the simulated sensor (its photoreceptor is
  # slow in the dark): a ground calibration, `ultrafine calibrate latency` on square runs of
  # other seeds (docs/perception.md#latency-calibration)
  - {name: tracker, type: StarTracker, params: {latency_ms: 42.0, origin_after_s: 0.5}}
  - {name: kalman, type: TranslationKalmanFilter}
  # 10 Hz + Kalman filter recovers the low-frequency motion (paper 4.3): scored without jitter
  - {name: evaluation, type: OpenLoopEvaluation, params: {truth_kind: nominal, skip_s: 0.5}}
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: batcher.packets}
  - {from: batcher.frame, to: hot_pixels.frame}
  - {from: hot_pixels.out, to: median.frame}
  - {from: median.out, to: detector.frame}
  - {from: detector.stars, to: tracker.stars}
  - {from: tracker.estimate, to: kalman.measurement}
  - {from: kalman.state, to: evaluation.estimate}
  - {from: camera.truth, to: evaluation.truth}
