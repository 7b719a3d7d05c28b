# sim-closed-loop.yaml with the stage behind the CANopen driver: the PID's targets go over a
# python-can bus to a CiA 402 drive. By default the bus is python-can's virtual one and the
# drive a simulated one backed by the same stage models; on the real drive:
#   --set interface=socketcan --set channel=can0 --set simulate_drive=false [--set node_id=N]
# Real time: the drive runs on the wall clock.
name: sim-closed-loop-can
clock: realtime
seed: "${seed}"
duration_s: "${duration_s}"
vars:
  trajectory: {default: circle, choices: [linear, square, circle, none], doc: "paper Table 3"}
  noise: {default: 1.0e-8, min: 0, doc: "paper noise level (0, 1e-9 .. 1e-7)"}
  duration_s: {default: 10.0, min: 0, doc: "graph time to simulate"}
  seed: {default: 1, doc: "random seed"}
  ra_deg: {default: 30.0, doc: "boresight right ascension (deg)"}
  dec_deg: {default: 30.0, doc: "boresight declination (deg)"}
  stage: {default: stepper, choices: [stepper, flexure], doc: "stage model"}
  loop_hz: {default: 10.0, min: 1, max: 2000, doc: "control loop rate (the paper: 10 Hz)"}
  dither_um: {default: auto, min: 0, doc: "most radius of a circular stage dither that keeps a stabilised field visible (auto: 0.7; 0: off)"}
  dither_adaptive: {default: true, doc: "the dither grows only while the estimates find too few stars (false: always at dither_um)"}
  dither_hz: {default: auto, min: 0.1, doc: "dither frequency (auto: one turn per window)"}
  interface: {default: virtual, doc: "python-can interface (socketcan for can0 on a Jetson)"}
  channel: {default: ultrafine-stage, doc: "CAN channel (can0 on a Jetson; any name on the virtual bus)"}
  simulate_drive: {default: true, doc: "start a simulated drive on the bus (needs interface virtual; false: the real drive)"}
  node_id: {default: 5, min: 1, max: 127, doc: "CANopen node id of the drive"}
  master_id: {default: 1, min: 1, max: 127, doc: "CANopen node id of the driver's heartbeat"}
  bitrate: {default: 0, min: 0, doc: "bus bit rate in bit/s (0: the interface's own; socketcan takes ip link's)"}
  window_ms: {default: auto, min: 0, doc: "events per estimate: the last window_ms (auto: at least 200 ms and two loop periods, blocks/control/loop_plan.py; 0: one loop period)"}
  adcs_jitter_arcsec: {default: auto, min: 0, doc: "per axis, the platform's jitter faster than the event sensor resolves, for the self-assessment (auto: the disturbance's at noise, as an ADCS would specify it; 0: what the sensor sees only)"}
# vars left at auto follow from loop_hz, stage and noise (blocks/control/loop_plan.py)
derive: ultrafine.blocks.control.loop_plan:closed_loop_vars
blocks:
  - {name: pointing, type: PointingDisturbance, params: {trajectory: "${trajectory}", noise: "${noise}"}}
  - {name: camera, type: EventCameraSim, params: {ra_deg: "${ra_deg}", dec_deg: "${dec_deg}", packet_hz: "${loop_hz}"}}
  - {name: perception, graph: parts/perception.yaml, params: {window_hz: "${loop_hz}", window_ms: "${window_ms}"}}  # batcher .. tracker
  - {name: kalman, type: TranslationKalmanFilter, params: {q_px_s2: 100.0, stage_window_ms: "${window_ms}"}}
  - {name: pid, type: PointingPid, params: {kp: 1.0, lead_ms: 0.0, stage_window_ms: "${window_ms}", dither_um: "${dither_um}", dither_hz: "${dither_hz}", dither_adaptive: "${dither_adaptive}"}}
  - {name: stage, type: CanStage, params: {mode: "${stage}", interface: "${interface}", channel: "${channel}", simulate_drive: "${simulate_drive}", node_id: "${node_id}", master_id: "${master_id}", bitrate: "${bitrate}", travel_um: 500.0, max_speed_um_s: 200.0, rate_hz: 1000.0}}
  - {name: self_assessment, type: PointingSelfAssessment, params: {stage_window_ms: "${window_ms}", unseen_arcsec: "${adcs_jitter_arcsec}"}}  # no truth
  - {name: evaluation, type: ClosedLoopEvaluation}
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: perception.packets}
  - {from: perception.estimate, to: [kalman.measurement, self_assessment.estimate]}
  - {from: kalman.state, to: [pid.estimate, evaluation.estimate]}
  - {from: pid.command, to: [stage.command, evaluation.command], policy: latest}
  - {from: stage.state, to: [camera.stage, kalman.stage, pid.stage, evaluation.stage, self_assessment.stage], hold: true}
  - {from: camera.truth, to: evaluation.truth}
