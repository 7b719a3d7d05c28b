"""Event camera settings (biases, thresholds, flips, crop) from a YAML file, loaded safely.

    driver: prophesee            # or inivation; optional, checked against the block's
    serial: "00050423"           # optional: which camera ("" = the first found)
    prophesee:
      bias_file: gen41.bias      # Prophesee's own format (``value % name`` lines), optional
      biases: {bias_diff_on: 25, bias_diff_off: 20}   # applied after bias_file
      erc_rate_ev_per_s: 20e6    # event rate controller limit, optional
    inivation:
      contrast_threshold_on: 3   # DVXplorer
      contrast_threshold_off: 3
      flip_horizontal: false
      flip_vertical: false
      crop_px: [0, 0, 320, 240]  # x, y, width, height
      batch_interval_ms: 1.0     # how often the camera hands over events

An unknown key, or a value of the wrong type, is an error naming the file and line.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml

from .camera_errors import CameraSettingsError

DRIVERS = ("prophesee", "inivation")
INIVATION_KEYS = {
    "contrast_threshold_on": int,
    "contrast_threshold_off": int,
    "flip_horizontal": bool,
    "flip_vertical": bool,
    "crop_px": list,
    "batch_interval_ms": float,
}
PROPHESEE_KEYS = {"bias_file": str, "biases": dict, "erc_rate_ev_per_s": float}


@dataclasses.dataclass(frozen=True)
class CameraSettings:
    """What a driver applies when it opens a camera; empty means the camera's defaults."""

    driver: str | None = None
    serial: str = ""
    biases: dict[str, int] = dataclasses.field(default_factory=dict)  # Prophesee, by name
    erc_rate_ev_per_s: float | None = None
    inivation: dict[str, Any] = dataclasses.field(default_factory=dict)  # INIVATION_KEYS


def _line(node) -> int:
    return node.start_mark.line + 1


def _check_keys(node, allowed, path: Path, where: str) -> dict[str, Any]:
    """The mapping ``node`` as {key: value node}, refusing keys not in ``allowed``."""
    if not isinstance(node, yaml.MappingNode):
        raise CameraSettingsError(path, _line(node), f"{where} must be a mapping")
    out = {}
    for key_node, value_node in node.value:
        key = key_node.value
        if key not in allowed:
            known = ", ".join(sorted(allowed))
            raise CameraSettingsError(
                path, _line(key_node), f"unknown key {key!r} in {where} (known: {known})"
            )
        out[key] = value_node
    return out


def _plain(node, path: Path):
    """The Python value of ``node``, built by the safe loader (no tags honoured)."""
    try:
        return yaml.safe_load(yaml.serialize(node))
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or str(exc)
        raise CameraSettingsError(path, _line(node), problem) from None


def _value(node, kind, path: Path, key: str):
    value = _plain(node, path)
    if kind is float and isinstance(value, (int, float, str)) and not isinstance(value, bool):
        try:
            return float(value)
        except ValueError:
            pass  # reported below
    if kind is int and isinstance(value, int) and not isinstance(value, bool):
        return value
    if kind in (bool, str, list, dict) and isinstance(value, kind):
        return value
    raise CameraSettingsError(path, _line(node), f"{key} must be {kind.__name__}, got {value!r}")


def parse_bias_file(path) -> dict[str, int]:
    """A Prophesee ``.bias`` file: one ``value % name`` per line (``#`` lines are comments)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CameraSettingsError(
            path, None, f"cannot read the bias file: {exc.strerror}"
        ) from None
    biases = {}
    for n, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        value, sep, name = line.partition("%")
        try:
            if not sep or not name.strip():
                raise ValueError
            biases[name.strip()] = int(value)
        except ValueError:
            raise CameraSettingsError(
                path, n, f"expected 'value % bias_name', got {line!r}"
            ) from None
    return biases


def load_camera_settings(path) -> CameraSettings:
    """Read and check a camera settings file (CameraSettingsError, with the line, if bad)."""
    path = Path(path)
    try:
        root = yaml.compose(path.read_text(), Loader=yaml.SafeLoader)
    except OSError as exc:
        raise CameraSettingsError(path, None, f"cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise CameraSettingsError(path, mark.line + 1 if mark else None, str(exc)) from None
    if root is None:
        return CameraSettings()
    top = _check_keys(root, {"driver", "serial", *DRIVERS}, path, "the settings")
    driver = _value(top["driver"], str, path, "driver") if "driver" in top else None
    if driver is not None and driver not in DRIVERS:
        raise CameraSettingsError(path, _line(top["driver"]), f"driver must be one of {DRIVERS}")
    serial = ""
    if "serial" in top:  # as written: 00050423 is a serial number, not the integer 50423
        node = top["serial"]
        if not isinstance(node, yaml.ScalarNode) or node.tag.startswith("tag:yaml.org,2002:python"):
            raise CameraSettingsError(path, _line(node), "serial must be plain text")
        serial = node.value
    pro, ini = {}, {}
    if "prophesee" in top:
        nodes = _check_keys(top["prophesee"], PROPHESEE_KEYS, path, "prophesee")
        pro = {k: _value(v, PROPHESEE_KEYS[k], path, k) for k, v in nodes.items()}
    if "inivation" in top:
        nodes = _check_keys(top["inivation"], INIVATION_KEYS, path, "inivation")
        ini = {k: _value(v, INIVATION_KEYS[k], path, k) for k, v in nodes.items()}
        crop = ini.get("crop_px")
        if crop is not None and (len(crop) != 4 or not all(isinstance(c, int) for c in crop)):
            raise CameraSettingsError(
                path, _line(nodes["crop_px"]), "crop_px must be [x, y, width, height] integers"
            )
    biases = parse_bias_file(path.parent / pro["bias_file"]) if "bias_file" in pro else {}
    for name, value in pro.get("biases", {}).items():
        if not isinstance(value, int) or isinstance(value, bool):
            raise CameraSettingsError(path, None, f"bias {name} must be an integer, got {value!r}")
        biases[str(name)] = value
    return CameraSettings(driver, serial, biases, pro.get("erc_rate_ev_per_s"), ini)
