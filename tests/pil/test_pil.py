"""``formation simulate --backend pil``: the followers' controllers on QEMU's mps2-an386.

- the protocol's CRC against a bit-by-bit CRC-16/CCITT-FALSE written here;
- a short line-circle run on the emulated Cortex-M4 gives the same log, bit for bit
  in the plant's state, as on the host twin (the same firmware server and
  controller built for x86-64, float) except where newlib's and glibc's ``expf``,
  ``atan2f``, ``sinf``, ``cosf`` round differently, and agrees with the double
  Python backend within float accuracy;
- the link's failures end a run with one line and keep the log: a refused
  (bad checksum) request, a garbled reply, a hung and an exited target.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest

from runtime.model.functions import load_model_functions
from runtime.pil import protocol
from runtime.pil.backend import Link, run
from runtime.pil.target import LinkError, Target
from runtime.scenario.spec import load_scenario
from runtime.sim.plan import make_plan
from runtime.sim.recording import Recording
from runtime.sim.simulate import simulate, with_overrides


def crc_ccitt_false(data: bytes) -> int:
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def test_crc_is_ccitt_false():
    assert protocol.crc16(b"123456789") == 0x29B1 == crc_ccitt_false(b"123456789")
    rng = np.random.default_rng(3)
    for n in (0, 1, 17, 64):
        data = bytes(rng.integers(0, 256, n, dtype=np.uint8))
        assert protocol.crc16(data) == crc_ccitt_false(data)


def test_frame_round_trip_and_garbling():
    fr = protocol.frame(protocol.STEP, 3, b"\x01\x02\x03", sync=protocol.SYNC_REPLY)
    reply = protocol.parse_reply(fr)
    assert (reply.command, reply.follower, reply.payload) == (b"S", 3, b"\x01\x02\x03")
    for i in range(1, len(fr)):
        bad = bytearray(fr)
        bad[i] ^= 0x10
        with pytest.raises(protocol.ProtocolError):
            protocol.parse_reply(bytes(bad))


SHORT = 0.3


@pytest.fixture(scope="module")
def short_runs(firmware):
    sc = with_overrides(load_scenario("line-circle"), duration=SHORT)
    funcs = load_model_functions(sc.model)
    out = {}
    for name, target in (("m4", "mps2-an386"), ("host", "host")):
        out[name] = _run(sc, funcs, Link(firmware, target))
    out["python"] = simulate(sc, "ra-smc", funcs, progress=False)
    return sc, out


def _run(sc, funcs, link, variant="ra-smc"):
    plan = make_plan(sc, variant, funcs=funcs, backend="pil")
    lay = plan.layout
    rec = Recording(plan.n_periods, (lay.n_robots, lay.n_followers), 1, None)
    ending = run(plan, rec, link=link)
    return ending.done, ending.problem, ending.stop, rec.store


def test_short_run_on_the_m4_is_the_host_twins_up_to_libm(short_runs):
    sc, out = short_runs
    n = int(round(SHORT / sc.controller_period))
    for name in ("m4", "host"):
        done, problem, stop, _ = out[name]
        assert (done, problem, stop) == (n, None, None), name
    m4, host = out["m4"][3], out["host"][3]
    for key in ("l", "psi", "u", "X_log"):
        a, b = m4[key], host[key]
        scale = 1.0 + np.max(np.abs(b))
        # float32 inputs and float arithmetic in both; only libm differs (ulps)
        assert np.max(np.abs(a - b)) <= 1e-4 * scale, key
    # the first period's inputs are the same floats: l, psi agree to an ulp or two
    assert np.allclose(m4["l"][:, 0], host["l"][:, 0], rtol=3e-7, atol=0)


def test_short_run_on_the_m4_agrees_with_the_double_python_backend(short_runs):
    sc, out = short_runs
    store, log = out["m4"][3], out["python"].log
    assert np.max(np.abs(store["l"].T - log.l)) < 1e-5
    assert np.max(np.abs(store["psi"].T - log.psi)) < 1e-5
    u_ref = log.u.reshape(len(log.t), -1)
    assert np.max(np.abs(store["u"].T - u_ref)) <= 1e-4 * (1 + np.max(np.abs(u_ref)))


def test_simulate_pil_through_the_runner(firmware):
    sc = with_overrides(load_scenario("line-circle"), duration=0.05)
    a = simulate(sc, "smc", backend="pil", progress=False)
    b = simulate(sc, "smc", backend="python", progress=False)
    assert a.completed and a.log.l.shape == b.log.l.shape
    assert np.max(np.abs(a.log.l - b.log.l)) < 1e-5


class _Flaky(Target):
    """The host twin whose ``receive`` fails as told after ``after`` good replies."""

    def __init__(self, argv, what, after, how):
        super().__init__(argv, what)
        self.after, self.how, self.count = after, how, 0

    def receive(self):
        self.count += 1
        if self.count > self.after:
            if self.how == "garble":
                data = bytearray(self._read(4))
                data += self._read(data[3] + 2)
                data[5] ^= 0x01
                try:
                    return protocol.parse_reply(bytes(data))
                except protocol.ProtocolError as exc:
                    raise LinkError(f"{self.what}: garbled reply ({exc})") from None
            if self.how == "refuse":  # a corrupted request: the target refuses it
                self.send(b"\xa5S\x00\x40" + bytes(64) + b"\x00\x00")
                super().receive()  # the reply to the last good request
        return super().receive()


class _FlakyLink(Link):
    def __init__(self, firmware, after, how):
        super().__init__(firmware, "host")
        object.__setattr__(self, "after", after)
        object.__setattr__(self, "how", how)

    def start(self):
        return _Flaky([str(self.firmware.host)], "the host twin", self.after, self.how)


@pytest.mark.parametrize(
    "how, says", [("garble", "garbled reply"), ("refuse", "refused a request frame: bad checksum")]
)
def test_a_bad_frame_ends_the_run_with_one_line_and_keeps_the_log(firmware, how, says):
    sc = with_overrides(load_scenario("line-circle"), duration=0.1)
    funcs = load_model_functions(sc.model)
    # hello, init, then 2 replies per period: fail within period 20
    done, problem, stop, store = _run(sc, funcs, _FlakyLink(firmware, 2 + 40, how))
    assert problem is None and stop is not None
    assert says in stop.reason and "\n" not in stop.reason
    assert done == 20 and stop.time == pytest.approx(20 * sc.controller_period)
    assert np.all(store["l"][:, :done] > 0) and np.all(store["l"][:, done:] == 0)


def test_a_hung_or_exited_target_ends_with_one_line(tmp_path):
    with Target(["sleep", "30"], "a hung target", timeout=0.3) as t:
        with pytest.raises(LinkError, match="no reply within 0.3 s"):
            t.hello()
    with Target(["sh", "-c", "echo boom >&2; exit 3"], "a crashing target") as t:
        with pytest.raises(LinkError, match="exited with code 3: boom"):
            t.hello()


def test_the_target_refuses_bad_requests(firmware):
    with Link(firmware, "mps2-an386").start() as t:
        assert t.hello()["n_rules"] == 625
        t.send(protocol.frame(b"Z", 0, b""))
        with pytest.raises(LinkError, match="unknown command"):
            t.receive()
        assert t.init(0, 2) == 0
        t.send(protocol.frame(protocol.STEP, 5, struct.pack("<16f", *range(16))))
        with pytest.raises(LinkError, match="no such follower"):
            t.receive()
        t.send(protocol.frame(protocol.STEP, 0, b"\x00" * 8))
        with pytest.raises(LinkError, match="bad length"):
            t.receive()


def test_without_the_toolchain_the_pil_backend_says_what_is_missing(monkeypatch, capsys, tmp_path):
    from runtime.cli import main
    from runtime.pil import firmware

    monkeypatch.setattr(firmware, "missing_tools", lambda: ["qemu-system-arm"])
    rc = main(
        [
            "simulate",
            "line-circle",
            "--backend",
            "pil",
            "--controller",
            "smc",
            "--duration",
            "0.01",
            "--no-figures",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    err = capsys.readouterr().err.strip()
    assert rc != 0 and len(err.splitlines()) == 1
    assert "needs qemu-system-arm" in err and "make toolchains" in err
    assert not (tmp_path / "o").exists()
