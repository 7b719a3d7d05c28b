"""The simulated sky and event camera: catalogue, optics, disturbances, event generation."""
