# Perception v2 on an event file: windows -> the event-driven star tracker (hot pixels,
# stars, association and the Kalman filter in one pass over each window's events; see
# docs/perception.md), scored against a truth CSV when one is given (t_us,x_px,y_px, the
# file's time base). Writes metrics.json and trajectory.csv into the run folder (its t_us
# in the file's own time base). The file's events are played from graph time 0 (see
# docs/replay.md); the run ends at the end of it.
name: replay-open-loop
clock: virtual
vars:
  events: {default: null, required: true, doc: "event file to play (Prophesee RAW EVT 3.0/2.0, ...)"}
  truth: {default: null, doc: "ground-truth CSV t_us,x_px,y_px (empty: none)"}
  window_ms: {default: 10.0, doc: "how often an estimate is made (ms): the tracker works per event, the window only sets the output rate"}
  latency_ms: {default: 0.0, min: 0, doc: "sensor latency calibration (our simulator: 42 ms; ultrafine calibrate latency measures it)"}
  start_s: {default: null, doc: "play from this file time (s)"}
  end_s: {default: null, doc: "stop at this file time (s)"}
  skip_s: {default: 0.5, min: 0, doc: "start-up time not scored (graph time from the file's start)"}
blocks:
  - {name: source, type: EventFileSource, params: {path: "${events}", truth_csv: "${truth}", start_s: "${start_s}", end_s: "${end_s}"}}
  - {name: batcher, type: Batcher, params: {window_ms: "${window_ms}"}}
  - {name: tracker, type: EventStarTracker, params: {latency_ms: "${latency_ms}", origin_after_s: "${skip_s}"}}
  - {name: evaluation, type: OpenLoopEvaluation, params: {truth_kind: total, skip_s: "${skip_s}"}}
connections:
  - {from: source.events, to: batcher.packets}
  - {from: batcher.events, to: tracker.events}
  - {from: tracker.state, to: evaluation.estimate}
  - {from: source.truth, to: evaluation.truth}
  - {from: source.time_base, to: evaluation.time_base}
