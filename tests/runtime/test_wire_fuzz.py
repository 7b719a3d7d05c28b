"""Fuzz the wire decoder (every message between processes and hosts): random bytes and
mutated encodings of real messages decode to a message or raise WireError, never
another exception. Derandomized in CI; tools/fuzz.py runs longer, seeded."""

from __future__ import annotations

import os

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ultrafine.blocks.messages.events import EVENT_DTYPE, EventPacket
from ultrafine.blocks.messages.perception import FilterState
from ultrafine.blocks.messages.stage import StageCommand, StageState
from ultrafine.runtime.messages import Scalar
from ultrafine.runtime.wire import WireError, decode, encode

FUZZ = settings(
    max_examples=int(os.environ.get("ULTRAFINE_FUZZ_EXAMPLES", "150")),
    derandomize="ULTRAFINE_FUZZ_EXAMPLES" not in os.environ,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
_EV = np.zeros(20, EVENT_DTYPE)
_EV["t"] = np.arange(20)
SEEDS = [
    encode(m)
    for m in (
        Scalar(t_us=5, value=1.5),
        StageCommand(t_us=9, x_um=1.0, y_um=-2.0, seq=3, vx_um_s=0.5),
        StageState(t_us=1, x_um=0.1, status=4),
        FilterState(t_us=7, valid=True, x_px=1.0, state="tracking", state_cov=np.eye(4)),
        EventPacket(t_us=100, t_start_us=0, t_end_us=100, events=_EV),
    )
]


def check(data: bytes) -> None:
    try:
        decode(data)
    except WireError as exc:
        assert str(exc).strip()


@FUZZ
@given(st.binary(max_size=300))
def test_random_bytes(data):
    check(data)


@FUZZ
@given(
    st.sampled_from(SEEDS),
    st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255)), max_size=6),
    st.integers(0, 10_000),
)
def test_mutated_messages(seed, edits, cut):
    data = bytearray(seed)
    for at, value in edits:
        data[at % len(data)] = value
    check(bytes(data[: max(cut, 1)]) if cut < len(data) else bytes(data))


def test_the_seeds_decode():
    assert [type(decode(s)).__name__ for s in SEEDS][:2] == ["Scalar", "StageCommand"]
