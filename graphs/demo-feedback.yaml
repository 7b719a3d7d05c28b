# A first-order plant under proportional control: the smallest closed loop.
# The controller's command reaches the plant through a sample-and-hold edge
# (the plant samples it at its own rate), which breaks the feedback cycle.
name: demo-feedback
clock: virtual
seed: 1
duration_s: "${duration_s}"
vars:
  duration_s: 5.0
  kp: {default: 4.0, doc: "proportional gain", min: 0}
blocks:
  - name: setpoint
    type: StepSource
    params: {rate_hz: 100, step_s: 0.5, after: 1.0}
  - name: error
    type: Difference
  - name: controller
    type: Gain
    params: {k: "${kp}"}
  - name: plant
    type: FirstOrderPlant
    params: {rate_hz: 1000, tau_s: 0.1}
  - name: tracking
    type: SignalStats
    params: {prefix: tracking_error, after_s: 2.0}
connections:
  - {from: setpoint.out, to: error.reference}
  - {from: plant.y, to: error.measurement}
  - {from: error.out, to: [controller.inp, tracking.inp]}
  - {from: controller.out, to: plant.u, hold: true}
