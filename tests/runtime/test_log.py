"""The simulation log: row-buffer layout, shape validation, the NPZ file on disk."""

from __future__ import annotations

import dataclasses
import zipfile

import numpy as np
import pytest

from runtime.base.errors import FormationError
from runtime.cli import main
from runtime.scenario.spec import load_scenario
from runtime.sim.simulate import simulate, with_overrides
from runtime.team.log import LOG_NAMES, SimulationLog, row_buffers

#: The NPZ entries of a log file of the paper's line-circle team (3 robots), in file
#: order: name, dtype, shape (``n`` samples). The on-disk format of every log file
#: (read from ``formation simulate line-circle --controller smc --duration 0.5``).
NPZ_ENTRIES = (
    ("t", "<f8", ("n",)),
    ("robot_ids", "<i8", (3,)),
    ("q", "<f8", ("n", 3, 3)),
    ("dq", "<f8", ("n", 3, 3)),
    ("follower_ids", "<i8", (2,)),
    ("leader_index", "<i8", (2,)),
    ("desired", "<f8", (2, 2)),
    ("l", "<f8", ("n", 2)),
    ("psi", "<f8", ("n", 2)),
    ("s", "<f8", ("n", 2, 2)),
    ("u", "<f8", ("n", 2, 2)),
    ("d", "<f8", ("n", 2, 2)),
    ("d_hat", "<f8", ("n", 2, 2)),
    ("theta_norm", "<f8", ("n", 2, 2)),
    ("u_leader", "<f8", ("n", 2)),
    ("controller", "<U3", ()),
    ("scenario", "<U11", ()),
    ("radius", "<f8", ()),
    ("delta", "<f8", (3, 2)),
    ("l_seen", "<f8", ("n", 2)),
    ("psi_seen", "<f8", ("n", 2)),
    ("x_seen", "<f8", ("n", 2, 6)),
    ("leader_seen", "<f8", ("n", 2, 8)),
    ("u_plant", "<f8", ("n", 3, 2)),
    ("at_limit", "<f8", ("n", 3)),
    ("lost", "<f8", ("n", 2)),
    ("v_perp", "<f8", ("n", 3)),
)
NAMES = tuple(name for name, _, _ in NPZ_ENTRIES)


def _shape(symbolic: tuple, n: int) -> tuple[int, ...]:
    return tuple(n if k == "n" else k for k in symbolic)


@pytest.fixture(scope="module")
def run():
    sc = with_overrides(load_scenario("line-circle"), duration=0.05)
    return simulate(sc, "smc", progress=False)


def _fields(log: SimulationLog) -> dict:
    return {f.name: getattr(log, f.name) for f in dataclasses.fields(log)}


def _equal(a: SimulationLog, b: SimulationLog) -> None:
    for name, value in _fields(a).items():
        other = getattr(b, name)
        if isinstance(value, np.ndarray):
            assert np.array_equal(value, other), name
            assert value.dtype == other.dtype and value.shape == other.shape, name
        else:
            assert type(value) is type(other) and value == other, name


# ----------------------------------------------------------------- the NPZ file


def test_round_trip_through_npz(run, tmp_path):
    log = run.log
    path = log.to_npz(tmp_path / "log.npz")
    back = SimulationLog.from_npz(path)
    _equal(log, back)
    assert back.controller == "smc" and back.scenario == "line-circle"
    assert back.radius == 0.05 and back.n_samples == 50
    assert not (tmp_path / "log.npz.part").exists()
    # writing the loaded log again gives the same bytes
    again = back.to_npz(tmp_path / "again.npz")
    assert again.read_bytes() == path.read_bytes()


def test_npz_is_what_np_savez_writes(run, tmp_path):
    """The file is ``np.savez`` of the fields by name, stored (not deflated)."""
    log = run.log
    path = log.to_npz(tmp_path / "log.npz")
    independent = tmp_path / "independent.npz"
    np.savez(
        independent, t=log.t, robot_ids=log.robot_ids, q=log.q, dq=log.dq,
        follower_ids=log.follower_ids, leader_index=log.leader_index, desired=log.desired,
        l=log.l, psi=log.psi, s=log.s, u=log.u, d=log.d, d_hat=log.d_hat,
        theta_norm=log.theta_norm, u_leader=log.u_leader, controller=np.array("smc"),
        scenario=np.array("line-circle"), radius=np.array(0.05), delta=run.delta,
        l_seen=log.l_seen, psi_seen=log.psi_seen, x_seen=log.x_seen,
        leader_seen=log.leader_seen, u_plant=log.u_plant, at_limit=log.at_limit, lost=log.lost,
        v_perp=-log.dq[..., 0] * np.sin(log.q[..., 2]) + log.dq[..., 1] * np.cos(log.q[..., 2]),
    )  # fmt: skip
    assert path.read_bytes() == independent.read_bytes()
    with zipfile.ZipFile(path) as z:
        infos = z.infolist()
    assert [i.filename for i in infos] == [f"{n}.npy" for n in NAMES]
    assert all(i.compress_type == zipfile.ZIP_STORED for i in infos)


def test_cli_log_loads_without_pickle(tmp_path):
    out = tmp_path / "out"
    args = ["simulate", "line-circle", "--controller", "smc", "--duration", "0.05"]
    assert main([*args, "--no-figures", "--out", str(out)]) == 0
    with np.load(out / "log-smc.npz", allow_pickle=False) as z:
        assert tuple(z.files) == NAMES
        n = z["t"].shape[0]
        assert n == 50
        for name, dtype, shape in NPZ_ENTRIES:
            assert z[name].dtype.str == dtype and z[name].shape == _shape(shape, n), name
        np.testing.assert_array_equal(z["t"], np.arange(50) * 1e-3)
        assert str(z["controller"]) == "smc" and str(z["scenario"]) == "line-circle"
        assert z["robot_ids"].tolist() == [1, 2, 3] and z["leader_index"].tolist() == [0, 0]
    log = SimulationLog.from_npz(out / "log-smc.npz")
    assert log.follower_ids.tolist() == [2, 3] and log.n_followers == 2


def test_empty_log_round_trips(run, tmp_path):
    """A run stopped in its first period logs no sample; its file still loads."""
    log = run.log
    empty = dataclasses.replace(
        log, t=log.t[:0], q=log.q[:0], dq=log.dq[:0], l=log.l[:0], psi=log.psi[:0],
        s=log.s[:0], u=log.u[:0], d=log.d[:0], d_hat=log.d_hat[:0], u_leader=log.u_leader[:0],
        theta_norm=log.theta_norm[:0], l_seen=log.l_seen[:0], psi_seen=log.psi_seen[:0],
        x_seen=log.x_seen[:0], leader_seen=log.leader_seen[:0], u_plant=log.u_plant[:0],
        at_limit=log.at_limit[:0], lost=log.lost[:0],
    )  # fmt: skip
    back = SimulationLog.from_npz(empty.to_npz(tmp_path / "empty.npz"))
    assert back.n_samples == 0 and back.q.shape == (0, 3, 3)
    _equal(empty, back)


def test_from_npz_rejects_what_is_not_a_log(run, tmp_path):
    arrays = run.log.arrays()
    missing = tmp_path / "missing.npz"
    np.savez(missing, **{k: v for k, v in arrays.items() if k != "d_hat"})
    with pytest.raises(FormationError, match=r"missing\.npz: not a simulation log: no d_hat"):
        SimulationLog.from_npz(missing)
    extra = tmp_path / "extra.npz"
    np.savez(extra, **arrays, theta=np.zeros(3))
    with pytest.raises(FormationError, match="unknown theta"):
        SimulationLog.from_npz(extra)
    bad = tmp_path / "bad.npz"
    np.savez(bad, **(arrays | {"u": arrays["u"][:, :1]}))
    with pytest.raises(FormationError, match=r"bad\.npz: simulation log: u has shape"):
        SimulationLog.from_npz(bad)
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, **(arrays | {"controller": np.array({"a": 1}, dtype=object)}))
    with pytest.raises(FormationError, match=r"pickled\.npz: not a simulation log NPZ"):
        SimulationLog.from_npz(pickled)
    text = tmp_path / "text.npz"
    text.write_text("not a zip\n")
    with pytest.raises(FormationError, match=r"text\.npz"):
        SimulationLog.from_npz(text)
    with pytest.raises(FormationError, match="no such file"):
        SimulationLog.from_npz(tmp_path / "absent.npz")


def test_to_npz_into_a_missing_folder_is_one_line(run, tmp_path):
    with pytest.raises(FormationError, match="cannot write"):
        run.log.to_npz(tmp_path / "no" / "such" / "log.npz")


# ----------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            lambda g: {"u": g.u[:, :1]},
            r"u has shape \(50, 1, 2\), expected \(n, F, 2\) = "
            r"\(50, 2, 2\)",
        ),
        (lambda g: {"l": g.l[:, 0]}, r"l has shape \(50,\), expected \(n, F\)"),
        (lambda g: {"q": g.q[:-1]}, r"q has shape \(49, 3, 3\)"),
        (lambda g: {"delta": g.delta[:2]}, r"delta has shape \(2, 2\), expected \(N, 2\)"),
        (lambda g: {"t": g.t[:, None]}, "t must have 1 dimension"),
        (lambda g: {"robot_ids": g.robot_ids[:2]}, "2 robots but 2 followers"),
        (lambda g: {"follower_ids": g.follower_ids * 1.0}, "follower_ids must be integers"),
        (lambda g: {"leader_index": np.array([0, 3])}, r"leader_index \[0, 3\]"),
        (lambda g: {"d_hat": g.d_hat.astype(complex)}, "d_hat must be real numbers"),
        (lambda g: {"controller": 3}, "controller must be a string"),
        (lambda g: {"radius": "big"}, "radius must be a number"),
    ],
)
def test_validation_names_the_field(run, change, message):
    with pytest.raises(FormationError, match=message):
        dataclasses.replace(run.log, **change(run.log))


def test_fields_are_float64_and_attribute_access_only(run):
    log = dataclasses.replace(run.log, desired=[[1, 2], [3, 4]])
    assert log.desired.dtype == np.float64 and log.desired.tolist() == [[1.0, 2.0], [3.0, 4.0]]
    with pytest.raises(dataclasses.FrozenInstanceError):
        log.l = log.l  # type: ignore[misc]
    with pytest.raises(TypeError):
        log["l"]  # type: ignore[index]
    assert repr(log) == (
        "SimulationLog(scenario='line-circle', controller='smc', n_samples=50, n_robots=3)"
    )


# ----------------------------------------------------------------- the row buffers


def test_row_buffers_are_period_major_views():
    store = row_buffers(7, 4, 3)
    assert tuple(store) == LOG_NAMES
    rows = {
        "l": 3,
        "psi": 3,
        "s": 6,
        "u": 6,
        "d": 6,
        "d_hat": 6,
        "theta_norm": 6,
        "u_leader": 2,
        "X_log": 24,
        "l_seen": 3,
        "psi_seen": 3,
        "x_seen": 18,
        "leader_seen": 24,
        "u_plant": 8,
        "at_limit": 4,
    }
    for name, buf in store.items():
        assert buf.shape == (rows[name], 7) and buf.dtype == np.float64
        assert buf.T.flags.c_contiguous  # one period's rows are contiguous
        assert not buf.any()


def test_from_rows_follows_the_documented_layout():
    """Row ``2 f + j`` is component ``j`` of follower ``f``; ``X_log`` row ``6 n + c``
    is state ``c`` of robot ``n``; sample ``m`` is at ``m * period``."""
    n, N, F = 5, 3, 2
    store = row_buffers(n, N, F)
    for k, buf in enumerate(store.values()):
        buf[...] = 1000 * k + np.arange(buf.size).reshape(buf.shape)
    log = SimulationLog.from_rows(
        store, period=0.25, robot_ids=(1, 2, 3), follower_ids=(2, 3), leader_index=(0, 1),
        desired=np.array([[0.3, 1.0], [0.4, -1.0]]), controller="smc", scenario="toy",
        radius=0.05, delta=np.zeros((3, 2)),
    )  # fmt: skip
    np.testing.assert_array_equal(log.t, [0.0, 0.25, 0.5, 0.75, 1.0])
    X = store["X_log"]
    for m in range(n):
        for r in range(N):
            assert log.q[m, r].tolist() == [X[6 * r + c, m] for c in range(3)]
            assert log.dq[m, r].tolist() == [X[6 * r + c, m] for c in range(3, 6)]
            assert log.states[m, r].tolist() == [X[6 * r + c, m] for c in range(6)]
        for f in range(F):
            assert log.l[m, f] == store["l"][f, m] and log.psi[m, f] == store["psi"][f, m]
            for name in ("s", "u", "d", "d_hat"):
                got = getattr(log, name)[m, f].tolist()
                assert got == [store[name][2 * f + j, m] for j in range(2)], name
        assert log.u_leader[m].tolist() == store["u_leader"][:, m].tolist()
    assert log.leader_index.tolist() == [0, 1]
    with pytest.raises(FormationError, match="row buffers"):
        SimulationLog.from_rows(
            {k: v for k, v in store.items() if k != "X_log"}, period=0.25, robot_ids=(1, 2, 3),
            follower_ids=(2, 3), leader_index=(0, 1), desired=np.zeros((2, 2)),
            controller="smc", scenario="toy", radius=0.05, delta=np.zeros((3, 2)),
        )  # fmt: skip


def test_the_run_log_is_the_team_of_the_scenario(run):
    log = run.log
    sc = load_scenario("line-circle")
    assert log.robot_ids.tolist() == list(sc.robot_ids)
    np.testing.assert_array_equal(log.desired, sc.desired())
    np.testing.assert_array_equal(log.q[0], sc.initial_poses())  # at the start poses
    assert not log.dq[0].any()  # at rest
    assert run.delta is log.delta and log.delta.shape == (3, 2)
    assert np.all(np.abs(log.delta) <= 0.15)  # eq. (30)


def test_reading_a_log_needs_numpy_only(run, tmp_path):
    """``runtime.team.log`` loads no CasADi, SymPy, Jinja2 or matplotlib: a log file is read
    with NumPy alone."""
    import subprocess
    import sys

    path = run.log.to_npz(tmp_path / "log.npz")
    code = (
        "import sys\nfrom runtime.team.log import SimulationLog\n"
        f"log = SimulationLog.from_npz({str(path)!r})\n"
        "print(log.n_samples, sorted(m for m in ('casadi', 'sympy', 'jinja2', 'matplotlib')"
        " if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "50 []"
