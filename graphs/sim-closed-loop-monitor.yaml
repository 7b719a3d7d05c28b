# sim-closed-loop.yaml with the live view (docs/monitor.md): the same loop, blocks and
# connections, plus a Monitor block that serves a page on http://127.0.0.1:8050/. It runs
# in real time by default so that a person can watch (--set clock=virtual: as fast as the
# CPU allows, with the same metrics as sim-closed-loop.yaml). The monitor's inputs have
# no handlers: it takes the newest samples at its own rate and never holds up the loop.
name: sim-closed-loop-monitor
clock: "${clock}"
seed: "${seed}"
duration_s: "${duration_s}"
vars:
  clock: {default: realtime, choices: [realtime, virtual], doc: "realtime: watchable; virtual: as fast as possible"}
  monitor_address: {default: 127.0.0.1, doc: "address the page is served on"}
  monitor_port: {default: 8050, min: 0, max: 65535, doc: "port of the page (0: a free one)"}
  monitor_hz: {default: 4.0, min: 0.1, max: 50, doc: "page updates per second"}
  trajectory: {default: circle, choices: [linear, square, circle, none], doc: "paper Table 3"}
  noise: {default: 1.0e-8, min: 0, doc: "paper noise level (0, 1e-9 .. 1e-7)"}
  duration_s: {default: 60.0, min: 0, doc: "graph time to simulate"}
  seed: {default: 1, doc: "random seed"}
  ra_deg: {default: 30.0, doc: "boresight right ascension (deg)"}
  dec_deg: {default: 30.0, doc: "boresight declination (deg)"}
  stage: {default: stepper, choices: [stepper, flexure], doc: "stage model"}
  loop_hz: {default: 10.0, min: 1, max: 2000, doc: "control loop rate (the paper: 10 Hz)"}
  window_ms: {default: auto, min: 0, doc: "events per estimate: the last window_ms (auto: at least 200 ms and two loop periods, blocks/control/loop_plan.py; 0: one loop period)"}
  dither_um: {default: auto, min: 0, doc: "most radius of a circular stage dither that keeps a stabilised field visible (auto: 0.7; 0: off)"}
  dither_adaptive: {default: true, doc: "the dither grows only while the estimates find too few stars (false: always at dither_um)"}
  dither_hz: {default: auto, min: 0.1, doc: "dither frequency (auto: one turn per window)"}
  adcs_jitter_arcsec: {default: auto, min: 0, doc: "per axis, the platform's jitter faster than the event sensor resolves, for the self-assessment (auto: the disturbance's at noise, as an ADCS would specify it; 0: what the sensor sees only)"}
# vars left at auto follow from loop_hz, stage and noise (blocks/control/loop_plan.py)
derive: ultrafine.blocks.control.loop_plan:closed_loop_vars
blocks:
  - {name: pointing, type: PointingDisturbance, params: {trajectory: "${trajectory}", noise: "${noise}"}}
  - {name: camera, type: EventCameraSim, params: {ra_deg: "${ra_deg}", dec_deg: "${dec_deg}", packet_hz: "${loop_hz}"}}
  - {name: perception, graph: parts/perception.yaml, params: {window_hz: "${loop_hz}", window_ms: "${window_ms}"}}  # batcher .. tracker
  - {name: kalman, type: TranslationKalmanFilter, params: {q_px_s2: 100.0, stage_window_ms: "${window_ms}"}}
  - {name: pid, type: PointingPid, params: {kp: 1.0, lead_ms: 0.0, stage_window_ms: "${window_ms}", dither_um: "${dither_um}", dither_hz: "${dither_hz}", dither_adaptive: "${dither_adaptive}"}}
  - {name: stage, type: SimulatedStage, params: {model: "${stage}"}}
  - {name: self_assessment, type: PointingSelfAssessment, params: {stage_window_ms: "${window_ms}", unseen_arcsec: "${adcs_jitter_arcsec}"}}  # no truth
  - {name: evaluation, type: ClosedLoopEvaluation}
  - {name: monitor, type: Monitor, params: {address: "${monitor_address}", port: "${monitor_port}", rate_hz: "${monitor_hz}"}}
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: perception.packets}
  - {from: perception.raw_frame, to: monitor.frame}
  - {from: perception.frame, to: monitor.clean}
  - {from: perception.stars, to: monitor.stars}
  - {from: perception.estimate, to: [kalman.measurement, self_assessment.estimate, monitor.estimate]}
  - {from: perception.map, to: monitor.matches}
  - {from: kalman.state, to: [pid.estimate, evaluation.estimate, monitor.state]}
  - {from: pid.command, to: [stage.command, evaluation.command], policy: latest}
  - {from: pid.command, to: monitor.command}
  - {from: stage.state, to: [camera.stage, kalman.stage, pid.stage, evaluation.stage, self_assessment.stage], hold: true}
  - {from: stage.state, to: monitor.stage}
  - {from: self_assessment.assessment, to: monitor.assessment}
  - {from: camera.truth, to: evaluation.truth}
