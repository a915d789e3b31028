"""The framed serial protocol between the host and the controller on the target.

One frame each way per follower and period. A request is
``0xA5, command, follower, n, payload[n], crc_hi, crc_lo``; a reply the same with
``0x5A`` first. The CRC is CRC-16/CCITT-FALSE (polynomial 0x1021, initial 0xFFFF,
:func:`binascii.crc_hqx`) over ``command, follower, n, payload``. Numbers are
little-endian (the Cortex-M cores and x86-64 all are): ``fsmc_real`` (float or
double, as the firmware's controller: hello's ``sizeof_real``) for the reals,
``int32``/``uint32`` for the rest. The C side is
``templates/pil/firmware_pil.{h,c}.jinja``, rendered with these constants.

Commands (request payload -> reply payload):

- ``H`` hello: ``()`` -> :data:`HELLO_FIELDS` (protocol version, rules, sizes);
- ``I`` init: ``(variant, n_followers)`` -> ``(rc)``: ``fsmc_init`` of each follower's
  controller with ``fsmc_default_config`` and the variant;
- ``S`` step (follower in the header): ``leader[n_refs * state], follower[state],
  desired[2], leader_input[2 n_refs]`` (the reference robots' states one after the other
  and their inputs as received: :func:`step_layout`; ``leader[6], follower[6],
  desired[2], leader_input[2]`` for the paper's l-psi followers of order 2) ->
  ``rc, u[2], l, psi, s[2], d_hat[2], theta_norm[2]`` (``fsmc_step``, eq. 11-21,
  then ``||Theta_q||`` for the log);
- ``Q`` query: ``()`` -> :data:`STATS_FIELDS` (steps, timer ticks in ``fsmc_step``,
  stack high-water mark);
- ``B`` bench (follower in the header): ``(n)`` -> ``(ticks_lo, ticks_hi, rc)``:
  ``n`` calls of ``fsmc_step`` on a copy of the follower's controller with its last
  inputs, timed as a whole;
- ``C`` calibrate: ``(n)`` -> ``(ticks_lo, ticks_hi)``: a loop of exactly
  :data:`CALIBRATION_INSNS_PER_ITERATION` instructions per iteration, ``n`` times;
- ``T`` trace: ``(k)`` -> up to :data:`TRACE_WORDS` ``uint32``: the ticks of the
  closed-loop ``fsmc_step`` calls ``k, k+1, ...`` since ``I`` (the first
  :data:`TRACE_STEPS` calls are kept).

The target answers ``E`` ``(reason)`` to a frame it cannot take (:data:`REFUSALS`)
and sends ``F`` :data:`FAULT_FIELDS` from its HardFault handler.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass

import numpy as np

VERSION = 1
SYNC_REQUEST = 0xA5
SYNC_REPLY = 0x5A
#: Largest payload of a frame (bytes): a step request of an l-l follower in double.
MAX_PAYLOAD = 192
HELLO, INIT, STEP, QUERY, BENCH, CALIBRATE, TRACE = b"H", b"I", b"S", b"Q", b"B", b"C", b"T"
REFUSED, FAULT = b"E", b"F"
COMMANDS = {
    "hello": HELLO,
    "init": INIT,
    "step": STEP,
    "query": QUERY,
    "bench": BENCH,
    "calibrate": CALIBRATE,
    "trace": TRACE,
    "refused": REFUSED,
    "fault": FAULT,
}
#: Reasons of an ``E`` reply.
REFUSALS = {1: "bad checksum", 2: "bad length", 3: "unknown command", 4: "no such follower"}
HELLO_FIELDS = (
    "version",
    "n_rules",
    "sizeof_controller",
    "max_followers",
    "sizeof_real",
    "stack_size",
)
STATS_FIELDS = (
    "steps",
    "ticks_lo",
    "ticks_hi",
    "ticks_max",
    "stack_used",
    "stack_step",
    "stack_size",
)
FAULT_FIELDS = ("cfsr", "hfsr", "mmfar", "bfar")
#: ``subs r0, r0, #1; bne 1b``: instructions per iteration of the calibration loop.
CALIBRATION_INSNS_PER_ITERATION = 2
#: Closed-loop steps whose ticks the target keeps, and ticks per ``T`` reply.
TRACE_STEPS = 1024
TRACE_WORDS = 32
#: Reals of a step's request for the paper's l-psi followers of order 2 (:func:`step_layout`)
#: and of every step's reply (after the int32 rc).
STEP_IN_REALS = 16
STEP_OUT_REALS = 10


@dataclass(frozen=True)
class StepLayout:
    """Where the arrays of ``fsmc_step`` sit in a step request's reals, for a controller
    of ``n_refs`` reference robots whose states have ``state_size`` entries."""

    n_refs: int
    state_size: int

    @property
    def follower_at(self) -> int:
        return self.n_refs * self.state_size

    @property
    def desired_at(self) -> int:
        return self.follower_at + self.state_size

    @property
    def input_at(self) -> int:
        return self.desired_at + 2

    @property
    def n_reals(self) -> int:
        return self.input_at + 2 * self.n_refs


def step_layout(n_refs: int = 1, state_size: int = 6) -> StepLayout:
    """The step request of a controller of ``n_refs`` reference robots (2: l-l) and states
    of ``state_size`` entries (3: order 1)."""
    return StepLayout(n_refs, state_size)


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (what the target computes)."""
    return binascii.crc_hqx(data, 0xFFFF)


def frame(command: bytes, follower: int, payload: bytes, sync: int = SYNC_REQUEST) -> bytes:
    """One frame: sync, command, follower, length, payload, CRC (big-endian)."""
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes > {MAX_PAYLOAD}")
    body = command + bytes((follower, len(payload))) + payload
    return bytes((sync,)) + body + struct.pack(">H", crc16(body))


@dataclass(frozen=True)
class Reply:
    """A reply frame, checked: its command, follower and payload."""

    command: bytes
    follower: int
    payload: bytes

    def words(self, fmt: str = "I") -> tuple[int, ...]:
        """The payload as little-endian 32-bit words."""
        return struct.unpack(f"<{len(self.payload) // 4}{fmt}", self.payload)


class ProtocolError(Exception):
    """A reply that is not a well-formed frame (garbled, truncated, wrong CRC)."""


def parse_reply(data: bytes) -> Reply:
    """Check and unpack one reply frame (exactly the bytes of the frame)."""
    if len(data) < 6 or data[0] != SYNC_REPLY:
        raise ProtocolError("no reply frame (bad sync byte)")
    n = data[3]
    if len(data) != 6 + n:
        raise ProtocolError(f"reply of {len(data)} bytes for a payload of {n}")
    body = data[1 : 4 + n]
    (crc,) = struct.unpack(">H", data[4 + n : 6 + n])
    if crc != crc16(body):
        raise ProtocolError("reply with a bad checksum")
    return Reply(data[1:2], data[2], data[4 : 4 + n])


def step_request(
    follower: int, reals: list[float] | tuple[float, ...] | np.ndarray, real_format: str = "f"
) -> bytes:
    """The ``S`` frame of one follower: the reals of :func:`step_layout` (the reference
    robots' states, the follower's, desired[2], the reference robots' inputs as received),
    as float (``real_format`` ``f``) or double (``d``)."""
    return frame(STEP, follower, struct.pack(f"<{len(reals)}{real_format}", *reals))


def step_reply(reply: Reply, real_format: str = "f") -> tuple[int, tuple[float, ...]]:
    """``(rc, (u0, u1, l, psi, s0, s1, d_hat0, d_hat1, theta_norm0, theta_norm1))``."""
    size = struct.calcsize(real_format)
    if len(reply.payload) != 4 + size * STEP_OUT_REALS:
        raise ProtocolError(f"step reply of {len(reply.payload)} bytes")
    (rc,) = struct.unpack("<i", reply.payload[:4])
    return rc, struct.unpack(f"<{STEP_OUT_REALS}{real_format}", reply.payload[4:])


def context(layout: StepLayout | None = None) -> dict[str, object]:
    """The constants the C side is rendered with, for a controller of ``layout`` (default:
    the paper's l-psi followers of order 2)."""
    lay = layout or step_layout()
    return {
        "version": VERSION,
        "sync_request": f"0x{SYNC_REQUEST:02X}u",
        "sync_reply": f"0x{SYNC_REPLY:02X}u",
        "max_payload": MAX_PAYLOAD,
        "commands": {k: f"'{v.decode()}'" for k, v in COMMANDS.items()},
        "refusals": REFUSALS,
        "step_in_reals": lay.n_reals,
        "step_follower_at": lay.follower_at,
        "step_desired_at": lay.desired_at,
        "step_input_at": lay.input_at,
        "step_out_reals": STEP_OUT_REALS,
        "trace_steps": TRACE_STEPS,
        "trace_words": TRACE_WORDS,
    }
