# The soak run's closed loop (tools/soak.py, docs/faults.md): sim-closed-loop.yaml without
# the evaluation block, whose residual table grows with the run by design (a 2-hour run
# would hold ~0.5 GB of it), so memory that grows here is a leak. The stage's state and
# the filter's are what the soak tool watches.
name: soak-closed-loop
clock: virtual
seed: "${seed}"
duration_s: "${duration_s}"
vars:
  trajectory: {default: circle, choices: [linear, square, circle, none], doc: "paper Table 3"}
  noise: {default: 1.0e-8, min: 0, doc: "paper noise level (0, 1e-9 .. 1e-7)"}
  duration_s: {default: 60.0, min: 0, doc: "graph time to simulate"}
  seed: {default: 1, doc: "random seed"}
  ra_deg: {default: 30.0, doc: "boresight right ascension (deg)"}
  dec_deg: {default: 30.0, doc: "boresight declination (deg)"}
  stage: {default: stepper, choices: [stepper, flexure], doc: "stage model"}
  loop_hz: {default: 10.0, min: 1, max: 2000, doc: "control loop rate (the paper: 10 Hz)"}
  window_ms: {default: 0.0, min: 0, doc: "events per estimate: the last window_ms (0: one loop period; longer: a sliding window, for fast loops)"}
  dither_um: {default: 0.0, min: 0, doc: "radius of a circular stage dither that keeps a stabilised field visible (0: off)"}
  dither_hz: {default: 25.0, min: 0.1, doc: "dither frequency: a whole number of turns per window_ms"}
blocks:
  - {name: pointing, type: PointingDisturbance, params: {trajectory: "${trajectory}", noise: "${noise}"}}
  - {name: camera, type: EventCameraSim, params: {ra_deg: "${ra_deg}", dec_deg: "${dec_deg}", packet_hz: "${loop_hz}"}}
  - {name: perception, graph: parts/perception.yaml, params: {window_hz: "${loop_hz}", window_ms: "${window_ms}"}}  # batcher .. tracker
  - {name: kalman, type: TranslationKalmanFilter, params: {q_px_s2: 100.0, stage_window_ms: "${window_ms}"}}
  - {name: pid, type: PointingPid, params: {kp: 1.0, lead_ms: 0.0, stage_window_ms: "${window_ms}", dither_um: "${dither_um}", dither_hz: "${dither_hz}"}}
  - {name: stage, type: SimulatedStage, params: {model: "${stage}"}}
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: perception.packets}
  - {from: perception.estimate, to: kalman.measurement}
  - {from: kalman.state, to: pid.estimate}
  - {from: pid.command, to: stage.command, policy: latest}
  - {from: stage.state, to: [camera.stage, kalman.stage, pid.stage], hold: true}
