"""Camera drivers: dv-processing's real code path on the recorded DVXplorer file (its
file reader stands in for a camera), and clear errors where an SDK or camera is missing."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from event_fixtures import EVENTS, need

from ultrafine.drivers.camera_errors import CameraError, CameraSdkMissing
from ultrafine.drivers.camera_settings import CameraSettings
from ultrafine.drivers.eventfiles.aedat4 import open_aedat4
from ultrafine.drivers.inivation_camera import InivationCamera
from ultrafine.drivers.prophesee_camera import PropheseeCamera

DVX = EVENTS / "dvxplorer_sample.aedat4"


def need_dvx() -> Path:
    pytest.importorskip("dv_processing")
    return need(DVX)


def test_inivation_driver_reads_a_recording_through_dv_processing():
    cam = InivationCamera(recording=need_dvx())
    assert (cam.width, cam.height, cam.live) == (320, 240, False)
    parts = []
    while cam.running:
        batch = cam.read()
        if batch is not None:
            parts.append(batch)
    cam.close()
    assert cam.read() is None and not cam.running
    got = np.concatenate(parts)
    assert np.array_equal(got, np.concatenate(list(open_aedat4(DVX))))  # our own decoder


def test_inivation_settings_a_recording_lacks_are_an_error():
    settings = CameraSettings(inivation={"contrast_threshold_on": 3})
    with pytest.raises(CameraError, match="has no setting contrast_threshold_on"):
        InivationCamera(recording=need_dvx(), settings=settings)


def test_inivation_errors(tmp_path):
    pytest.importorskip("dv_processing")
    with pytest.raises(CameraError, match="no such file"):
        InivationCamera(recording=tmp_path / "none.aedat4")
    bad = tmp_path / "bad.aedat4"
    bad.write_bytes(b"garbage" * 10)
    with pytest.raises(CameraError, match=r"dv-processing cannot open recording .*bad\.aedat4"):
        InivationCamera(recording=bad)
    with pytest.raises(CameraError, match="no iniVation camera is connected"):
        InivationCamera()  # there is no camera on this machine


def test_missing_sdks_name_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "dv_processing", None)  # as if not installed
    with pytest.raises(
        CameraSdkMissing, match=r"dv-processing.*pip install 'ultrafine\[inivation\]'"
    ):
        InivationCamera()
    for name in ("metavision_core", "metavision_core.event_io", "metavision_hal"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(CameraSdkMissing, match="Metavision's Python bindings .* install OpenEB"):
        PropheseeCamera()


@pytest.mark.skipif("metavision_hal" in sys.modules, reason="Metavision is installed")
def test_prophesee_without_metavision_here():
    try:
        import metavision_hal  # noqa: F401
    except ImportError:
        with pytest.raises(CameraSdkMissing, match="OpenEB is not on PyPI"):
            PropheseeCamera()
    else:
        pytest.skip("Metavision is installed: a camera test needs hardware")
