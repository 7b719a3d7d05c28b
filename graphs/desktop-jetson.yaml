# The closed loop deployed on two machines (docs/deployment.md). The Jetson beside the
# camera and the stage runs the whole real-time loop: event source, batcher, denoisers,
# detector, tracker, Kalman filter, PID and the CANopen stage driver on can0. The desktop
# (ground station) runs the evaluation and the monitoring: a recording of the loop's
# signals (with Foxglove JSON mirrors). No edge of the control path crosses the link, so
# the loop runs on when the desktop goes; the edges to the desktop never block the Jetson.
# The event source here is the simulator (pointing + camera) standing in for the camera.
#   jetson:  ultrafine run graphs/desktop-jetson.yaml --host jetson
#   desktop: ultrafine run graphs/desktop-jetson.yaml --host desktop
# CI (tests/runtime/test_netns_graphs.py): --set can_interface=virtual
#   --set simulate_drive=true and namespace addresses for the endpoints.
name: desktop-jetson
clock: realtime
seed: "${seed}"
duration_s: "${duration_s}"
vars:
  duration_s: {default: 20.0, min: 0, doc: "graph time to run"}
  seed: {default: 1, doc: "random seed"}
  trajectory: {default: circle, choices: [linear, square, circle, none], doc: "paper Table 3"}
  noise: {default: 1.0e-8, min: 0, doc: "paper noise level"}
  loop_hz: {default: 10.0, min: 1, max: 2000, doc: "control loop rate"}
  stage: {default: stepper, choices: [stepper, flexure], doc: "stage model / drive mode"}
  can_interface: {default: socketcan, doc: "python-can interface (virtual in CI)"}
  can_channel: {default: can0, doc: "CAN channel"}
  simulate_drive: {default: false, doc: "a simulated CiA 402 drive on the bus (CI)"}
  command_deadline_ms: {default: 250.0, min: 1, doc: "the stage holds after this long without a command"}
  max_age_ms: {default: 300.0, min: 1, doc: "estimates and commands older than this are dropped (counted as stale)"}
  jetson_ip: {default: 192.168.10.2, doc: "the Jetson's address on the direct link"}
  desktop_ip: {default: 192.168.10.1, doc: "the desktop's address on the direct link"}
  jetson_port: {default: 7447, doc: "zenoh port on the Jetson"}
  desktop_port: {default: 7447, doc: "zenoh port on the desktop"}
  lease_ms: {default: 3000, min: 100, doc: "a silent link is dropped after this long, then re-dialled"}
hosts:
  jetson:
    mode: peer
    listen: ["tcp/${jetson_ip}:${jetson_port}"]
    connect: ["tcp/${desktop_ip}:${desktop_port}"]
    lease_ms: "${lease_ms}"
  desktop:
    mode: peer
    listen: ["tcp/${desktop_ip}:${desktop_port}"]
    connect: ["tcp/${jetson_ip}:${jetson_port}"]
    lease_ms: "${lease_ms}"
    record: true
blocks:
  # Jetson, process perception: the event source and the pipeline up to the tracker
  - {name: pointing, type: PointingDisturbance, host: jetson, process: perception, params: {trajectory: "${trajectory}", noise: "${noise}"}}
  - {name: camera, type: EventCameraSim, host: jetson, process: perception, params: {packet_hz: "${loop_hz}"}}
  - {name: perception, graph: parts/perception.yaml, host: jetson, process: perception, params: {window_hz: "${loop_hz}"}}  # batcher .. tracker
  # Jetson, process control: estimation, control and the stage driver
  - {name: control, graph: parts/stage-control.yaml, host: jetson, process: control, params: {stage: "${stage}", can_interface: "${can_interface}", can_channel: "${can_channel}", simulate_drive: "${simulate_drive}", command_deadline_ms: "${command_deadline_ms}", max_age_ms: "${max_age_ms}"}}  # kalman, pid, stage
  # Jetson: the loop's own estimate of its error, from what it has (no ground truth)
  - {name: self_assessment, type: PointingSelfAssessment, host: jetson, process: control}
  # desktop: evaluation (and the recording below: the monitoring)
  - {name: evaluation, type: ClosedLoopEvaluation, host: desktop}
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: perception.packets}
  - {from: perception.estimate, to: [control.measurement, self_assessment.estimate]}
  - {from: control.stage, to: [camera.stage, self_assessment.stage], hold: true}
  # to the desktop: never blocking the Jetson
  - {from: control.state, to: evaluation.estimate}
  - {from: control.command, to: evaluation.command}
  - {from: control.stage, to: evaluation.stage, hold: true}
  - {from: camera.truth, to: evaluation.truth}
record: {ports: [tracker.estimate, kalman.state, pid.command, stage.state, self_assessment.assessment], foxglove: true}
