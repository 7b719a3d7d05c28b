# sim-closed-loop.yaml on perception v2: the event star tracker's estimate (its Kalman
# filter updated by every event, the stage's own motion taken out of the events) drives
# the PID. Better than the paper's chain at 1e-9 and 1e-8 (the stepper at 10 Hz: every
# Table 4 cell below the paper's at the worst of 5 seeds, `ultrafine reproduce`'s
# closed_stepper10_v2), worse at 1e-7 (11-22 arcsec against the jitter's floor of 8.4),
# and it loses the field at 1e-7 on the 500 Hz flexure loop
# (docs/perception.md#in-the-closed-loop-the-stage-taken-out-of-the-events): not yet the
# default. `ultrafine bench loop` times its chain.
name: sim-closed-loop-v2
clock: virtual
seed: "${seed}"
duration_s: "${duration_s}"
vars:
  trajectory: {default: circle, choices: [linear, square, circle, none], doc: "paper Table 3"}
  noise: {default: 1.0e-8, min: 0, doc: "paper noise level (0, 1e-9 .. 1e-7)"}
  duration_s: {default: 20.0, min: 0, doc: "graph time to simulate"}
  seed: {default: 1, doc: "random seed"}
  ra_deg: {default: 30.0, doc: "boresight right ascension (deg)"}
  dec_deg: {default: 30.0, doc: "boresight declination (deg)"}
  stage: {default: stepper, choices: [stepper, flexure], doc: "stage model"}
  loop_hz: {default: 10.0, min: 1, max: 2000, doc: "control loop rate (the paper: 10 Hz)"}
  window_ms: {default: 0.0, min: 0, doc: "the batcher's window (0: one loop period; longer: sliding windows, whose events the tracker takes once)"}
  dither_um: {default: 0.0, min: 0, doc: "radius of a circular stage dither that keeps a stabilised field visible (0: off)"}
  dither_hz: {default: 25.0, min: 0.1, doc: "dither frequency: a whole number of turns per window_ms"}
  velocity_feedforward: {default: auto, min: 0, max: 2, doc: "fraction of the tracker's velocity the PID sends as the target's (auto: 1 on the stepper, 0.5 on the flexure)"}
# velocity_feedforward left at auto follows from the stage (blocks/control/loop_plan.py)
derive: ultrafine.blocks.control.loop_plan:v2_loop_vars
blocks:
  - {name: pointing, type: PointingDisturbance, params: {trajectory: "${trajectory}", noise: "${noise}"}}
  - {name: camera, type: EventCameraSim, params: {ra_deg: "${ra_deg}", dec_deg: "${dec_deg}", packet_hz: "${loop_hz}"}}
  - {name: batcher, type: Batcher, params: {window_hz: "${loop_hz}", window_ms: "${window_ms}"}}
  # perception v2: the field's translation from each event (docs/perception.md); the
  # stage's reported position is taken out of the events, so the filter follows the sky
  - {name: tracker, type: EventStarTracker, params: {latency_ms: 35.0, origin_after_s: 0.5}}
  # kp 0.7: the stage's moves are seen through the sensor's lag (tens of ms); with full
  # corrections (kp 1, all the velocity) loops of 10-50 Hz on the flexure stage ring
  # (docs/control.md); the stepper takes all the velocity (loop_plan.py)
  - {name: pid, type: PointingPid, params: {kp: 0.7, velocity_feedforward: "${velocity_feedforward}", lead_ms: 0.0, dither_um: "${dither_um}", dither_hz: "${dither_hz}"}}
  - {name: stage, type: SimulatedStage, params: {model: "${stage}"}}
  - {name: evaluation, type: ClosedLoopEvaluation}
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: batcher.packets}
  - {from: batcher.events, to: tracker.events}
  - {from: tracker.state, to: [pid.estimate, evaluation.estimate]}
  - {from: pid.command, to: [stage.command, evaluation.command], policy: latest}
  - {from: stage.state, to: [camera.stage, tracker.stage, pid.stage, evaluation.stage], hold: true}
  - {from: camera.truth, to: evaluation.truth}
