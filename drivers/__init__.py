"""The outside world: cameras, the CANopen stage driver and its simulated drive, event files.

python-can, canopen and the camera SDKs are imported here only, and only by the module that
needs them: import ``ultrafine.drivers.canopen_stage`` for the stage, ``ultrafine.drivers.
eventfiles`` for the file formats. Nothing here imports the framework or the blocks.
"""
