# The simulated sky and event camera alone: a catalogue star field drifting on the
# sensor along one of the paper's trajectories, with the paper's noise levels.
# Extended by sim-open-loop.yaml and sim-closed-loop.yaml.
name: sim-events
clock: virtual
seed: "${seed}"
duration_s: "${duration_s}"
vars:
  trajectory: {default: circle, choices: [linear, square, circle, none], doc: "paper Table 3"}
  noise: {default: 1.0e-8, min: 0, doc: "paper noise level (0, 1e-9 .. 1e-6)"}
  duration_s: {default: 10.0, min: 0, doc: "graph time to simulate"}
  seed: {default: 1, doc: "random seed"}
  ra_deg: {default: 30.0, doc: "boresight right ascension (deg)"}
  dec_deg: {default: 30.0, doc: "boresight declination (deg)"}
blocks:
  - name: pointing
    type: PointingDisturbance
    params: {trajectory: "${trajectory}", noise: "${noise}"}
  - name: camera
    type: EventCameraSim
    params: {ra_deg: "${ra_deg}", dec_deg: "${dec_deg}"}
connections:
  - {from: pointing.drift, to: camera.drift}
