# The paper's 100 Hz high-frequency mode (section 5.4.1) on the simulator of
# sim-events.yaml: 10 ms batches, no Kalman filter; each batch's translation is scored
# against the true translation with the jitter in it.
name: sim-high-frequency
clock: virtual
seed: "${seed}"
duration_s: "${duration_s}"
vars:
  trajectory: {default: linear, choices: [linear, square, circle, none], doc: "paper Table 3"}
  noise: {default: 1.0e-6, min: 0, doc: "paper noise level (0, 1e-9 .. 1e-6)"}
  duration_s: {default: 10.0, min: 0, doc: "graph time to simulate"}
  seed: {default: 1, doc: "random seed"}
  ra_deg: {default: 30.0, doc: "boresight right ascension (deg)"}
  dec_deg: {default: 30.0, doc: "boresight declination (deg)"}
  window_ms: {default: 10.0, doc: "batch window (the paper: 10 ms)"}
blocks:
  - {name: pointing, type: PointingDisturbance, params: {trajectory: "${trajectory}", noise: "${noise}"}}
  - {name: camera, type: EventCameraSim, params: {ra_deg: "${ra_deg}", dec_deg: "${dec_deg}", packet_hz: 100.0}}
  - {name: batcher, type: Batcher, params: {window_ms: "${window_ms}"}}
  - {name: hot_pixels, type: HotPixelFilter}
  # a jump makes OFF events where a star was and ON events where it is: follow the ON ones
  - {name: detector, type: StarDetector, params: {polarity: "on"}}
  - {name: tracker, type: StarTracker, params: {origin_after_s: 0.5}}
  - {name: evaluation, type: OpenLoopEvaluation, params: {truth_kind: total, skip_s: 0.5}}
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: batcher.packets}
  - {from: batcher.frame, to: hot_pixels.frame}
  - {from: hot_pixels.out, to: detector.frame}
  - {from: detector.stars, to: tracker.stars}
  - {from: tracker.estimate, to: evaluation.estimate}
  - {from: camera.truth, to: evaluation.truth}
