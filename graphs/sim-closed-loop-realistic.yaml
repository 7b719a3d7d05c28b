# A realistic exposure (issue 5): no paper trajectory, but what a small satellite's ADCS
# leaves behind, slow drift of tens of arcsec over the exposure plus reaction-wheel
# harmonics at 40-120 Hz of 1-3 arcsec, held by the flexure stage. The drift is slow: a
# 100 Hz loop on 400 ms event windows holds it; the wheels are far beyond any loop fed by
# event windows, so their harmonics are learnt from the events and cancelled by a 1 kHz
# feed-forward. ASTERIA's on-orbit figure to beat: 0.5 arcsec RMS over 20 minutes.
name: sim-closed-loop-realistic
clock: virtual
seed: "${seed}"
duration_s: "${duration_s}"
vars:
  duration_s: {default: 1200.0, min: 0, doc: "graph time to simulate (20 minutes)"}
  seed: {default: 1, doc: "random seed"}
  ra_deg: {default: 30.0, doc: "boresight right ascension (deg)"}
  dec_deg: {default: 30.0, doc: "boresight declination (deg)"}
  drift_arcsec_s: {default: 0.05, doc: "ADCS drift rate (60 arcsec over 20 minutes)"}
  wander_arcsec: {default: 15.0, min: 0, doc: "ADCS limit cycle amplitude (100 s period)"}
  wheel_47_arcsec: {default: 2.0, min: 0, doc: "reaction-wheel harmonic at 47 Hz, per axis"}
  wheel_83_arcsec: {default: 1.5, min: 0, doc: "reaction-wheel harmonic at 83 Hz, per axis"}
  wheel_118_arcsec: {default: 1.0, min: 0, doc: "reaction-wheel harmonic at 118 Hz, per axis"}
  wheel_drift_hz_s: {default: 0.0, doc: "each harmonic's frequency changes by this much a second (wheels spinning up: +; the ADCS reports the speeds)"}
  loop_hz: {default: 100.0, min: 1, max: 2000, doc: "control loop rate (estimates per second)"}
  window_ms: {default: 400.0, min: 0, doc: "sliding event window per estimate (whole dither turns)"}
  q_px_s2: {default: 1.0, min: 0.001, doc: "Kalman process noise: an ADCS drifts smoothly"}
  dither_um: {default: 0.4, min: 0, doc: "radius of the circular stage dither (0: off): it costs r / sqrt(2) per axis; at 0.35 the stars fell silent (seed 5, 55 s)"}
  dither_hz: {default: 5.0, min: 0.1, doc: "dither frequency"}
  latency_ms: {default: 100.0, min: 0, doc: "how late the events see this stabilised, dithered field's slow motion (calibrated on seeds 11-12: docs/control.md; the closed loops' 35 ms fits a moving field)"}
  feedforward_gain: {default: 0.15, min: 0, max: 1, doc: "learning rate of the wheel-harmonic feed-forward (0: off; 0.3 learnt twice as fast and left twice the noise: 0.55 / 0.56 against 0.53 / 0.51, seeds 1-5, 20 s)"}
blocks:
  - name: pointing
    type: PointingDisturbance
    params:
      components:
        - {kind: linear, speed_arcsec_s: "${drift_arcsec_s}", angle_deg: 30.0}
        - {kind: sine, freq_hz: 0.01, amplitude_x_arcsec: "${wander_arcsec}", amplitude_y_arcsec: "${wander_arcsec}"}
        - {kind: random_walk, sigma_arcsec_per_sqrt_s: 0.2, rate_hz: 100.0}
        - {kind: sine, freq_hz: 47.0, wheel: true, drift_hz_s: "${wheel_drift_hz_s}", amplitude_x_arcsec: "${wheel_47_arcsec}", amplitude_y_arcsec: "${wheel_47_arcsec}", phase_y_deg: 90.0}
        - {kind: sine, freq_hz: 83.0, wheel: true, drift_hz_s: "${wheel_drift_hz_s}", amplitude_x_arcsec: "${wheel_83_arcsec}", amplitude_y_arcsec: "${wheel_83_arcsec}", phase_x_deg: 30.0, phase_y_deg: 150.0}
        - {kind: sine, freq_hz: 118.0, wheel: true, drift_hz_s: "${wheel_drift_hz_s}", amplitude_x_arcsec: "${wheel_118_arcsec}", amplitude_y_arcsec: "${wheel_118_arcsec}", phase_x_deg: 60.0, phase_y_deg: 10.0}
  - {name: camera, type: EventCameraSim, params: {ra_deg: "${ra_deg}", dec_deg: "${dec_deg}", packet_hz: "${loop_hz}"}}
  - {name: perception, graph: parts/perception.yaml, params: {window_hz: "${loop_hz}", window_ms: "${window_ms}", latency_ms: "${latency_ms}"}}  # batcher .. tracker
  - {name: kalman, type: TranslationKalmanFilter, params: {q_px_s2: "${q_px_s2}", stage_window_ms: "${window_ms}"}}
  # the wheels' speeds come from the ADCS (followed as they change): their harmonics are learnt from the events
  # (amplitude and phase) and cancelled by feed-forward, far above the loop's bandwidth
  - {name: harmonics, type: HarmonicEstimator, params: {freqs_hz: [47.0, 83.0, 118.0], gain: "${feedforward_gain}"}}
  - {name: pid, type: PointingPid, params: {kp: 1.0, stage_window_ms: "${window_ms}", dither_um: "${dither_um}", dither_hz: "${dither_hz}", command_hz: 1000.0}}
  - {name: stage, type: SimulatedStage, params: {model: flexure}}
  - {name: self_assessment, type: PointingSelfAssessment, params: {stage_window_ms: "${window_ms}"}}  # no truth
  - {name: evaluation, type: ClosedLoopEvaluation}
connections:
  - {from: pointing.drift, to: camera.drift}
  - {from: camera.events, to: [perception.packets, harmonics.events]}
  - {from: perception.stars, to: harmonics.stars}
  - {from: pointing.wheels, to: harmonics.speeds}  # the ADCS's wheel tachometers
  - {from: harmonics.model, to: [pid.harmonics, self_assessment.harmonics], policy: latest}
  - {from: perception.estimate, to: [kalman.measurement, self_assessment.estimate]}
  - {from: kalman.state, to: [pid.estimate, evaluation.estimate]}
  - {from: pid.command, to: [stage.command, evaluation.command], policy: latest}
  - {from: stage.state, to: [camera.stage, kalman.stage, pid.stage, evaluation.stage, self_assessment.stage], hold: true}
  - {from: camera.truth, to: evaluation.truth}
