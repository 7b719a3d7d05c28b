# The paper's perception chain, once (docs/graphs.md, "Parts"): event packets in, the star
# field's translation out. Batcher -> hot pixels -> 3x3 median -> star detector -> tracker.
# Used as a block by the sim-*, soak and desktop-jetson graphs:
#   - {name: perception, graph: parts/perception.yaml, params: {window_hz: "${loop_hz}"}}
#   - {from: camera.events, to: perception.packets}
#   - {from: perception.estimate, to: kalman.measurement}
# Its blocks keep their names (batcher, hot_pixels, median, detector, tracker): metrics,
# recordings and --set tracker.latency_ms=... name them as before.
name: perception
description: "event packets to the star field's translation: the paper's chain"
vars:
  window_ms: {default: 10.0, min: 0, doc: "events per estimate: the last window_ms (0: one period of window_hz)"}
  window_hz: {default: 0.0, min: 0, doc: "estimates a second (0: one per window, windows tiling the time)"}
  latency_ms: {default: 35.0, min: 0, doc: "the sensor's low-light lag of the event centroids (docs/perception.md)"}
  origin_after_s: {default: 0.5, min: 0, doc: "the map origin is taken after this graph time"}
blocks:
  - {name: batcher, type: Batcher, params: {window_hz: "${window_hz}", window_ms: "${window_ms}"}}
  - {name: hot_pixels, type: HotPixelFilter}
  - {name: median, type: MedianFilter}
  - {name: detector, type: StarDetector}
  - {name: tracker, type: StarTracker, params: {latency_ms: "${latency_ms}", origin_after_s: "${origin_after_s}"}}
connections:
  - {from: batcher.frame, to: hot_pixels.frame}
  - {from: hot_pixels.out, to: median.frame}
  - {from: median.out, to: detector.frame}
  - {from: detector.stars, to: tracker.stars}
inputs:
  packets: batcher.packets
outputs:
  estimate: tracker.estimate
  stars: detector.stars
  raw_frame: batcher.frame
  frame: median.out
  map: tracker.map_view
