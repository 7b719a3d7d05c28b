# The simulator of sim-open-loop.yaml recorded to an event file (EVT 3.0 .raw, or .npz) and
# its ground truth to a truth CSV (t_us,x_px,y_px), for graphs/replay-open-loop.yaml.
# Relative paths land in the run folder.
name: sim-record-events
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
  mag_limit: {default: 10.0, doc: "faintest star simulated (fewer stars: lower)"}
  hot_pixels: {default: 10, min: 0, doc: "number of hot pixels"}
  leak_rate_hz: {default: 0.03, min: 0, doc: "leak (ON) noise events per pixel per second"}
  shot_rate_hz: {default: 0.05, min: 0, doc: "shot noise events per pixel per second"}
  events: {default: events.raw, doc: "event file written (.raw EVT 3.0 or .npz)"}
  truth: {default: truth.csv, doc: "truth CSV written (null: none)"}
  truth_kind: {default: total, choices: [total, nominal], doc: "truth with jitter or without"}
  t_offset_us: {default: 0, min: 0, doc: "added to every time written (a clock started earlier)"}
blocks:
  - {name: pointing, type: PointingDisturbance, params: {trajectory: "${trajectory}", noise: "${noise}"}}
  - name: camera
    type: EventCameraSim
    params:
      ra_deg: "${ra_deg}"
      dec_deg: "${dec_deg}"
      mag_limit: "${mag_limit}"
      hot_pixels: "${hot_pixels}"
      leak_rate_hz: "${leak_rate_hz}"
      shot_rate_hz: "${shot_rate_hz}"
  - name: writer
    type: EventFileWriter
    params: {path: "${events}", truth_csv: "${truth}", truth_kind: "${truth_kind}", t_offset_us: "${t_offset_us}"}
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: writer.events}
  - {from: camera.truth, to: writer.truth}
