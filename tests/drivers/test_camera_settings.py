"""Camera settings files: what they give, and the errors (file and line) for bad ones."""

from __future__ import annotations

import pytest

from ultrafine.drivers.camera_errors import CameraSettingsError
from ultrafine.drivers.camera_settings import CameraSettings, load_camera_settings, parse_bias_file

FULL = """\
driver: prophesee
serial: 00050423
prophesee:
  bias_file: gen41.bias
  biases: {bias_diff_on: 25}
  erc_rate_ev_per_s: 20e6
inivation:
  contrast_threshold_on: 3
  flip_vertical: true
  crop_px: [0, 0, 320, 240]
  batch_interval_ms: 2
"""


def write(tmp_path, text: str, name: str = "cam.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_full_file(tmp_path):
    write(tmp_path, "# saved by Metavision\n299 % bias_diff\n 40 % bias_diff_on\n\n", "gen41.bias")
    s = load_camera_settings(write(tmp_path, FULL))
    assert s.driver == "prophesee" and s.serial == "00050423"
    assert s.biases == {"bias_diff": 299, "bias_diff_on": 25}  # the file, then the overrides
    assert s.erc_rate_ev_per_s == 20e6
    assert s.inivation == {
        "contrast_threshold_on": 3,
        "flip_vertical": True,
        "crop_px": [0, 0, 320, 240],
        "batch_interval_ms": 2.0,
    }


def test_empty_file_means_defaults(tmp_path):
    assert load_camera_settings(write(tmp_path, "# nothing\n")) == CameraSettings()


@pytest.mark.parametrize(
    "text, line, message",
    [
        ("driver: inivation\nexposure: 3\n", 2, "unknown key 'exposure' in the settings"),
        ("inivation:\n  contrast_on: 3\n", 2, r"unknown key 'contrast_on' in inivation \(known"),
        ("prophesee:\n  biases: {}\n  bias_dif: 3\n", 3, "unknown key 'bias_dif'"),
        ("driver: davis\n", 1, "driver must be one of"),
        ("inivation:\n  flip_vertical: 3\n", 2, "flip_vertical must be bool"),
        ("inivation:\n  crop_px: [0, 0, 10]\n", 2, r"crop_px must be \[x, y, width, height\]"),
        ("inivation: [1, 2]\n", 1, "inivation must be a mapping"),
        ("driver: [unclosed\n", 2, "expected"),
        ("prophesee:\n  biases: {bias_fo: high}\n", None, "bias bias_fo must be an integer"),
    ],
)
def test_bad_files_name_the_line(tmp_path, text, line, message):
    path = write(tmp_path, text)
    with pytest.raises(CameraSettingsError, match=message) as err:
        load_camera_settings(path)
    assert err.value.line == line
    assert str(err.value).startswith(str(path))


def test_nothing_is_constructed_from_tags(tmp_path):
    path = write(tmp_path, "serial: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(CameraSettingsError, match=":1: serial must be plain text"):
        load_camera_settings(path)
    path = write(tmp_path, "inivation:\n  flip_vertical: !!python/object/apply:os.getpid []\n")
    with pytest.raises(CameraSettingsError, match=":2: could not determine a constructor"):
        load_camera_settings(path)


def test_bias_file_errors(tmp_path):
    with pytest.raises(CameraSettingsError, match=r"bad.bias:2: expected 'value % bias_name'"):
        parse_bias_file(write(tmp_path, "10 % bias_fo\nbias_hpf 20\n", "bad.bias"))
    with pytest.raises(CameraSettingsError, match="cannot read the bias file"):
        load_camera_settings(write(tmp_path, "prophesee:\n  bias_file: none.bias\n"))
