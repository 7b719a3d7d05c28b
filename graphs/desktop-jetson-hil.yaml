# Hardware in the loop over two machines (docs/deployment.md): the desktop simulates the
# sky and the event camera (and evaluates against the simulator's truth); the Jetson runs
# the perception and the control and drives the stage on can0, whose measured position
# goes back to the simulator. The two edges of the loop that cross the link are fresh or
# nothing: event packets and the stage state older than max_age_ms are dropped, counted
# (run.json edges: stale) and never acted on; without events the stage holds.
#   desktop: ultrafine run graphs/desktop-jetson-hil.yaml --host desktop
#   jetson:  ultrafine run graphs/desktop-jetson-hil.yaml --host jetson
name: desktop-jetson-hil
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
  events_max_age_ms: {default: 100.0, min: 1, doc: "event packets older than this are dropped"}
  state_max_age_ms: {default: 100.0, min: 1, doc: "stage states older than this are dropped"}
  jetson_ip: {default: 192.168.10.2, doc: "the Jetson's address on the direct link"}
  desktop_ip: {default: 192.168.10.1, doc: "the desktop's address on the direct link"}
  jetson_port: {default: 7447, doc: "zenoh port on the Jetson"}
  desktop_port: {default: 7447, doc: "zenoh port on the desktop"}
  lease_ms: {default: 3000, min: 100, doc: "a silent link is dropped after this long, then re-dialled"}
hosts:
  jetson:
    listen: ["tcp/${jetson_ip}:${jetson_port}"]
    connect: ["tcp/${desktop_ip}:${desktop_port}"]
    lease_ms: "${lease_ms}"
  desktop:
    listen: ["tcp/${desktop_ip}:${desktop_port}"]
    connect: ["tcp/${jetson_ip}:${jetson_port}"]
    lease_ms: "${lease_ms}"
    record: true
blocks:
  # desktop: the simulated sky and camera, and the evaluation against its truth
  - {name: pointing, type: PointingDisturbance, host: desktop, params: {trajectory: "${trajectory}", noise: "${noise}"}}
  - {name: camera, type: EventCameraSim, host: desktop, params: {packet_hz: "${loop_hz}"}}
  - {name: evaluation, type: ClosedLoopEvaluation, host: desktop}
  # Jetson: perception, estimation, control, the stage driver
  - {name: perception, graph: parts/perception.yaml, host: jetson, params: {window_hz: "${loop_hz}"}}  # batcher .. tracker
  - {name: self_assessment, type: PointingSelfAssessment, host: jetson}  # the loop's own error, no truth
  - {name: control, graph: parts/stage-control.yaml, host: jetson, params: {stage: "${stage}", can_interface: "${can_interface}", can_channel: "${can_channel}", simulate_drive: "${simulate_drive}", command_deadline_ms: "${command_deadline_ms}", max_age_ms: "${max_age_ms}"}}  # kalman, pid, stage
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: perception.packets, policy: latest, max_age_ms: "${events_max_age_ms}"}  # crosses
  - {from: perception.estimate, to: [control.measurement, self_assessment.estimate]}
  - {from: control.stage, to: camera.stage, hold: true, policy: latest, max_age_ms: "${state_max_age_ms}"}  # crosses
  - {from: camera.truth, to: evaluation.truth}
  - {from: control.state, to: evaluation.estimate}  # crosses
  - {from: control.command, to: evaluation.command}  # crosses
  - {from: control.stage, to: evaluation.stage, hold: true}  # crosses
  - {from: control.stage, to: self_assessment.stage, hold: true}
record: {ports: [camera.truth, tracker.estimate, kalman.state, pid.command, stage.state, self_assessment.assessment]}
