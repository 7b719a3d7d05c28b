# Estimation, control and the CANopen stage driver: what the Jetson runs beside the stage in
# both deployment graphs (desktop-jetson.yaml and desktop-jetson-hil.yaml; docs/deployment.md).
# The translation estimate in; the filtered state, the commands and the stage's state out.
name: stage-control
description: "estimate in, stage driven over CANopen: Kalman filter, PID, CanStage"
vars:
  stage: {default: stepper, choices: [stepper, flexure], doc: "drive mode: Profile Position or CSP"}
  can_interface: {default: socketcan, doc: "python-can interface (virtual in CI)"}
  can_channel: {default: can0, doc: "CAN channel"}
  simulate_drive: {default: false, doc: "a simulated CiA 402 drive on the bus (CI)"}
  command_deadline_ms: {default: 250.0, min: 1, doc: "the stage holds after this long without a command"}
  max_age_ms: {default: 300.0, min: 1, doc: "estimates and commands older than this are dropped (counted as stale)"}
blocks:
  - {name: kalman, type: TranslationKalmanFilter, params: {q_px_s2: 100.0}}
  - {name: pid, type: PointingPid, params: {kp: 1.0, lead_ms: 0.0}}
  - {name: stage, type: CanStage, params: {mode: "${stage}", interface: "${can_interface}", channel: "${can_channel}", simulate_drive: "${simulate_drive}", travel_um: 500.0, max_speed_um_s: 200.0, rate_hz: 100.0, command_deadline_ms: "${command_deadline_ms}"}}
connections:
  - {from: kalman.state, to: pid.estimate, policy: latest, max_age_ms: "${max_age_ms}"}
  - {from: pid.command, to: stage.command, policy: latest, max_age_ms: "${max_age_ms}"}
  - {from: stage.state, to: [kalman.stage, pid.stage], hold: true}
inputs:
  measurement: kalman.measurement
outputs:
  state: kalman.state
  command: pid.command
  stage: stage.state
