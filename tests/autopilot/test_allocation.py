"""Thrust allocation (autopilot/allocation.py) and thruster config (core/thruster_config.py)."""

import math
import random
import tomllib

import pytest

from autopilot.allocation import TwinThrusterAllocator, thrust_to_raw
from core.thruster_config import ThrusterConfigError, load_thrusters, thrusters_from_toml
from core.thrusters import RAW_MAX, ThrusterSpec, generalised_forces
from sitl.thrusters import EscEmulator, Thruster

# (a) the paper's CyberShip II: must realise tau_u in [-250, 250] N, tau_r in [-450, 450] N m
# (errata row 13). Corner: |T| = (250 + 450/0.5)/2 = 575 N <= 0.06 * 100^2 = 600 N.
PAPER = load_thrusters("cybership2_paper_twin")
OTTER = load_thrusters("otter")


def _steady(specs, raw):
    """Steady-state thrusts of a command through the SITL thruster model (huge dt)."""
    out = []
    for s, c in zip(specs, raw):
        th = Thruster(s)
        th.step(c, 1e6)
        out.append(th.thrust_N())
    return out


def _quant_tol(specs):
    """Bound on |achieved - demanded| from int14 rounding and the deadband edge."""
    tol_t = 0.0
    for s in specs:
        n_lim = max(s.n_max_radps, -s.n_min_radps)
        k = max(s.k_pos, s.k_neg)
        step = 2 * k * n_lim * (n_lim / RAW_MAX) * 0.5 + 1e-9          # dT/dn * dn/2 at full speed
        edge = k * ((s.deadband_raw + 1) / RAW_MAX * n_lim) ** 2        # deadband-edge thrust
        tol_t = max(tol_t, step, edge)
    arm = max(abs(s.y_m) for s in specs)
    return len(specs) * tol_t, len(specs) * tol_t * arm


# -- config -----------------------------------------------------------------------------

def test_shipped_layouts_are_the_published_figures():
    # Otter: vessels.md section 3
    assert [(s.y_m, s.k_pos, s.k_neg, s.n_max_radps, s.n_min_radps, s.time_constant_s) for s in OTTER] == \
        [(-0.395, 0.01108, 0.006445, 104.0, -102.0, 0.1), (0.395, 0.01108, 0.006445, 104.0, -102.0, 0.1)]
    # paper layout: symmetric 600 N propellers at +-0.5 m (errata row 13)
    assert [(s.y_m, s.k_pos, s.k_neg, s.n_max_radps) for s in PAPER] == [(-0.5, 0.06, 0.06, 100.0), (0.5, 0.06, 0.06, 100.0)]


def _tables():
    from core.vessel import VESSEL_DIR

    return tomllib.loads((VESSEL_DIR / "otter.toml").read_text())["thrusters"]


@pytest.mark.parametrize("index, key, value, msg", [
    (1, "k_neg", 0.0, "vessel otter: [[thrusters]][1].k_neg must be > 0"),
    (0, "n_min_radps", 10.0, "vessel otter: [[thrusters]][0].n_min_radps must be < 0"),
    (0, "deadband", 1.2, "vessel otter: [[thrusters]][0].deadband must be in [0, 1)"),
    (1, "y_m", "0.4", "vessel otter: [[thrusters]][1].y_m must be a finite number, got '0.4'"),
    (1, "k_pos", True, "vessel otter: [[thrusters]][1].k_pos must be a finite number, got True"),
    (0, "thrust", 3.0, "vessel otter: [[thrusters]][0]: unknown field 'thrust'"),
    (1, "name", "port", "vessel otter: [[thrusters]][1].name 'port' is used twice"),
    (0, "name", 7, "vessel otter: [[thrusters]][0].name must be a non-empty string"),
])
def test_config_errors_name_the_field(index, key, value, msg):
    tables = _tables()
    tables[index][key] = value
    with pytest.raises(ThrusterConfigError) as exc:
        thrusters_from_toml(tables, "vessel otter")
    assert str(exc.value).startswith(msg)


def test_config_missing_field_and_empty():
    tables = _tables()
    del tables[1]["time_constant_s"]
    with pytest.raises(ThrusterConfigError, match=r"vessel otter: \[\[thrusters\]\]\[1\]: missing field time_constant_s"):
        thrusters_from_toml(tables, "vessel otter")
    with pytest.raises(ThrusterConfigError, match="non-empty array"):
        thrusters_from_toml([], "vessel otter")
    with pytest.raises(ThrusterConfigError, match=r"\[\[thrusters\]\]\[0\] must be a table"):
        thrusters_from_toml([3], "vessel otter")


# -- allocation -------------------------------------------------------------------------

def test_otter_achievable_box():
    box = TwinThrusterAllocator(OTTER).max_forces()
    t_max, t_min = 0.01108 * 104**2, -0.006445 * 102**2
    assert box.tau_u_max_N == pytest.approx(2 * t_max)          # 239.7 N
    assert box.tau_u_min_N == pytest.approx(2 * t_min)          # -134.1 N
    assert box.tau_r_max_Nm == pytest.approx(0.395 * (t_max - t_min))   # 73.8 N m
    assert box.tau_r_min_Nm == pytest.approx(-0.395 * (t_max - t_min))


@pytest.mark.parametrize("specs", [PAPER, OTTER], ids=["paper", "otter"])
def test_round_trip_random_sweep(specs):
    alloc = TwinThrusterAllocator(specs)
    box = alloc.max_forces()
    tol_u, tol_r = _quant_tol(specs)
    rng = random.Random(20190)
    n_feasible = 0
    for _ in range(3000):
        u = rng.uniform(box.tau_u_min_N, box.tau_u_max_N)
        r = rng.uniform(box.tau_r_min_Nm, box.tau_r_max_Nm)
        res = alloc.allocate(u, r)
        assert all(isinstance(c, int) and -RAW_MAX <= c <= RAW_MAX for c in res.raw)
        # what the SITL produces from these commands is exactly what the allocator reports
        tu, tr = generalised_forces(_steady(specs, res.raw), specs)
        assert (tu, tr) == pytest.approx((res.achieved_tau_u_N, res.achieved_tau_r_Nm), rel=1e-12, abs=1e-12)
        if alloc.is_feasible(u, r):
            n_feasible += 1
            assert not res.limited
            assert abs(tu - u) <= tol_u and abs(tr - r) <= tol_r
        else:
            assert res.limited
            assert tr == pytest.approx(r, abs=tol_r)  # |r| within the yaw range: yaw is kept
    assert n_feasible > 1000


def test_small_demands_are_deadband_compensated():
    alloc = TwinThrusterAllocator(OTTER)
    edge = OTTER[0].deadband_raw + 1
    assert alloc.allocate(0.0, 0.0).raw == (0, 0)
    assert alloc.allocate(0.01, 0.0).raw == (edge, edge)
    assert alloc.allocate(-0.01, 0.0).raw == (-edge, -edge)
    assert alloc.allocate(0.0, 0.001).raw == (edge, -edge)   # port ahead, starboard astern
    assert thrust_to_raw(OTTER[0], 1e-9) == 0
    res = alloc.allocate(0.01, 0.0)
    assert 0 < res.achieved_tau_u_N < 0.2 and not res.limited


def test_paper_box_is_realisable():
    alloc = TwinThrusterAllocator(PAPER)
    for u in (-250.0, 250.0):
        for r in (-450.0, 450.0):
            assert alloc.is_feasible(u, r)
            res = alloc.allocate(u, r)
            assert not res.limited
            assert res.achieved_tau_u_N == pytest.approx(u, abs=0.5)
            assert res.achieved_tau_r_Nm == pytest.approx(r, abs=0.5)
            # a few % margin: the worst propeller is at 575 of 600 N
            assert max(abs(t) for t in res.thrust_N) == pytest.approx(575.0, abs=0.5)
    inner = alloc.inscribed_box(450.0)
    assert inner.tau_u_min_N <= -250.0 and inner.tau_u_max_N >= 250.0
    assert (inner.tau_u_max_N, alloc.max_forces().tau_r_max_Nm) == pytest.approx((300.0, 600.0))


def test_infeasible_keeps_yaw_and_reduces_surge():
    otter = TwinThrusterAllocator(OTTER)
    t_max, t_min, l = OTTER[0].thrust_max_N, OTTER[0].thrust_min_N, 0.395
    tol_u, tol_r = _quant_tol(OTTER)
    # full ahead plus a 40 N m turn: yaw kept, surge cut to what the differential allows
    res = otter.allocate(500.0, 40.0)
    assert res.limited
    assert res.achieved_tau_r_Nm == pytest.approx(40.0, abs=tol_r)
    assert res.achieved_tau_u_N == pytest.approx(2 * (t_max - 40.0 / (2 * l)), abs=tol_u)
    assert res.raw[0] == RAW_MAX  # port propeller (turns to starboard) at full
    # full astern plus a turn: same rule with the weaker reverse
    res = otter.allocate(-500.0, -20.0)
    assert res.achieved_tau_r_Nm == pytest.approx(-20.0, abs=tol_r)
    assert res.achieved_tau_u_N == pytest.approx(2 * (t_min + 20.0 / (2 * l)), abs=tol_u)
    # the yaw moment alone infeasible: scaled to the largest, sign kept
    for sign in (1.0, -1.0):
        res = otter.allocate(0.0, sign * 500.0)
        assert res.limited
        assert res.achieved_tau_r_Nm == pytest.approx(sign * l * (t_max - t_min), rel=1e-9)
        assert res.achieved_tau_u_N == pytest.approx(t_max + t_min, rel=1e-9)  # the only surge there
    paper = TwinThrusterAllocator(PAPER)
    res = paper.allocate(1000.0, 300.0)   # |u| + 2|r| = 1600 > 1200
    assert res.limited
    assert res.achieved_tau_r_Nm == pytest.approx(300.0, abs=0.5)
    assert res.achieved_tau_u_N == pytest.approx(600.0, abs=0.5)


def test_otter_reversing_does_not_spiral():
    """vessels.md section 4: pure astern with a weaker reverse must give zero yaw moment."""
    alloc = TwinThrusterAllocator(OTTER)
    for u in (-20.0, -100.0, -134.0, -300.0):
        res = alloc.allocate(u, 0.0)
        assert res.raw[0] == res.raw[1] < 0
        assert res.achieved_tau_r_Nm == 0.0
        assert res.achieved_tau_u_N == pytest.approx(max(u, 2 * OTTER[0].thrust_min_N), abs=0.1)
    # astern while turning: the weaker reverse is accounted for, the yaw moment is as asked
    res = alloc.allocate(-60.0, 10.0)
    assert not res.limited
    assert res.achieved_tau_r_Nm == pytest.approx(10.0, abs=0.05)
    assert res.achieved_tau_u_N == pytest.approx(-60.0, abs=0.1)
    # turning on the spot: one propeller ahead, one astern, and no net surge. An allocator
    # that ignored the weaker reverse (k_pos both ways) would leave a forward surge of
    # ~10 N here: the boat circles instead of turning in place.
    res = alloc.allocate(0.0, 20.0)
    assert res.raw[0] > 0 > res.raw[1]
    assert res.achieved_tau_u_N == pytest.approx(0.0, abs=0.1)
    assert res.achieved_tau_r_Nm == pytest.approx(20.0, abs=0.05)
    s = OTTER[0]
    naive = [round(math.copysign(math.sqrt(abs(t) / s.k_pos), t) / s.n_max_radps * RAW_MAX)
             for t in (20.0 / 0.79, -20.0 / 0.79)]
    naive_u, _ = generalised_forces([s.steady_thrust_from_raw(c) for c in naive], OTTER)
    assert naive_u > 5.0


def test_non_finite_in_zero_out():
    alloc = TwinThrusterAllocator(OTTER)
    bad = [(math.nan, 0.0), (0.0, math.nan), (math.inf, 0.0), (0.0, -math.inf), (math.nan, math.inf), (None, 1.0), ("x", 0.0)]
    for u, r in bad:
        res = alloc.allocate(u, r)
        assert res.raw == (0, 0) and res.limited
        assert res.thrust_N == (0.0, 0.0)
        assert math.isfinite(res.achieved_tau_u_N) and math.isfinite(res.achieved_tau_r_Nm)


def test_raw_values_always_int14():
    alloc = TwinThrusterAllocator(OTTER)
    rng = random.Random(7)
    values = [0.0, 1e-300, -1e-300, 1e300, -1e300, 5e-7, -5e-7]
    for _ in range(500):
        values.append(rng.uniform(-1e4, 1e4))
    for u in values:
        for r in (values[rng.randrange(len(values))], 0.0):
            res = alloc.allocate(u, r)
            assert all(type(c) is int and -RAW_MAX <= c <= RAW_MAX for c in res.raw)
            assert all(math.isfinite(t) for t in res.thrust_N)


def test_allocation_through_the_esc():
    alloc = TwinThrusterAllocator(OTTER)
    esc = EscEmulator(OTTER)
    res = alloc.allocate(80.0, -15.0)
    t = 0.0
    for _ in range(200):  # 2 s at 100 Hz, 20 time constants
        esc.command(res.raw, t)
        esc.step(t, 0.01)
        t += 0.01
    tu, tr = generalised_forces(esc.thrusts_N(), OTTER)
    assert (tu, tr) == pytest.approx((80.0, -15.0), abs=0.05)


def test_three_thrusters_and_bad_layouts():
    mid = ThrusterSpec(name="centre", y_m=0.0, k_pos=0.01108, k_neg=0.006445, n_max_radps=104.0,
                       n_min_radps=-102.0, time_constant_s=0.1)
    specs = (OTTER[0], mid, OTTER[1])
    alloc = TwinThrusterAllocator(specs)
    res = alloc.allocate(150.0, 20.0)
    assert not res.limited
    assert (res.achieved_tau_u_N, res.achieved_tau_r_Nm) == pytest.approx((150.0, 20.0), abs=0.2)
    res = alloc.allocate(1000.0, 20.0)
    assert res.limited and res.achieved_tau_r_Nm == pytest.approx(20.0, abs=0.2)
    with pytest.raises(ValueError, match="at least 2"):
        TwinThrusterAllocator(OTTER[:1])
    with pytest.raises(ValueError, match="same lateral position"):
        TwinThrusterAllocator((OTTER[0], OTTER[0]))


# -- the twin fast path equals the generic code ------------------------------------------

ASYM = (
    ThrusterSpec(name="port", y_m=-0.31, k_pos=0.012, k_neg=0.005, n_max_radps=110.0, n_min_radps=-95.0,
                 time_constant_s=0.1, deadband=0.03),
    ThrusterSpec(name="stbd", y_m=0.47, k_pos=0.009, k_neg=0.007, n_max_radps=98.0, n_min_radps=-101.0,
                 time_constant_s=0.1, deadband=0.0),
)


def _generic(specs, zero_thrust_N=1e-6):
    """An allocator forced onto the generic n-thruster code (the reference)."""
    alloc = TwinThrusterAllocator(specs, zero_thrust_N)
    alloc._twin = None
    return alloc


def _same(a, b):
    # repr tells -0.0 from 0.0 and compares every float exactly
    return repr(a) == repr(b) and all(type(c) is int for c in a.raw)


def _demands(alloc, rng, n):
    box = alloc.max_forces()
    r_lo, r_hi = alloc.yaw_range_Nm()
    special = [0.0, -0.0, 1e-300, -1e-300, 5e-7, -5e-7, 1e300, -1e300, box.tau_u_min_N, box.tau_u_max_N,
               r_lo, r_hi, r_lo * (1 + 1e-15), r_hi * (1 - 1e-15), r_hi * (1 + 1e-12)]
    out = [(u, r) for u in special for r in special]
    for _ in range(n):
        k = rng.random()
        if k < 0.6:
            out.append((rng.uniform(1.3 * box.tau_u_min_N, 1.3 * box.tau_u_max_N),
                        rng.uniform(1.3 * r_lo, 1.3 * r_hi)))
        elif k < 0.8:  # small demands: deadband compensation and the zero threshold
            out.append((rng.uniform(-0.05, 0.05), rng.uniform(-0.01, 0.01)))
        elif k < 0.9:  # on the yaw limits
            out.append((rng.uniform(-300.0, 300.0), rng.choice([r_lo, r_hi])))
        else:
            out.append((rng.uniform(-1e6, 1e6), rng.uniform(-1e6, 1e6)))
    return out


@pytest.mark.parametrize("specs", [PAPER, OTTER, ASYM, tuple(reversed(ASYM))],
                         ids=["paper", "otter", "asym", "asym-reversed"])
def test_twin_fast_path_equals_generic_code(specs):
    fast, ref = TwinThrusterAllocator(specs), _generic(specs)
    assert fast._twin is not None
    rng = random.Random(hash(tuple(s.y_m for s in specs)) & 0xFFFF)
    for u, r in _demands(fast, rng, 20000):
        assert _same(fast.allocate(u, r), ref.allocate(u, r)), (u, r)
    for u, r in [(math.nan, 0.0), (0.0, math.inf), ("1.5", 2), (3, "x"), (None, 0.0), (True, False)]:
        assert _same(fast.allocate(u, r), ref.allocate(u, r)), (u, r)


def test_twin_fast_path_with_another_zero_threshold():
    fast, ref = TwinThrusterAllocator(OTTER, zero_thrust_N=0.5), _generic(OTTER, zero_thrust_N=0.5)
    rng = random.Random(3)
    for _ in range(5000):
        u, r = rng.uniform(-3.0, 3.0), rng.uniform(-1.0, 1.0)
        assert _same(fast.allocate(u, r), ref.allocate(u, r))


def test_twin_fast_path_not_taken_with_a_thruster_on_the_centreline():
    centre = ThrusterSpec(name="centre", y_m=0.0, k_pos=0.01108, k_neg=0.006445, n_max_radps=104.0,
                          n_min_radps=-102.0, time_constant_s=0.1)
    alloc = TwinThrusterAllocator((centre, OTTER[1]))
    assert alloc._twin is None  # its surge coefficient is 0: the generic code handles it
    res = alloc.allocate(30.0, -5.0)
    assert res.achieved_tau_r_Nm == pytest.approx(-5.0, abs=0.1)
    assert TwinThrusterAllocator((OTTER[0], centre, OTTER[1]))._twin is None


@pytest.mark.parametrize("factor", [1 + 1e-14, 1 + 1e-12, 1 + 1e-10, 1 + 1e-8, 1 + 1e-4])
def test_twin_fast_path_equals_generic_code_at_the_yaw_vertices(factor):
    """Widen the yaw range a little past the polygon: the surge interval at the extreme yaw
    moment is then empty by rounding (a vertex, lo > hi) or truly (the fallback), both branches."""
    for specs in (PAPER, OTTER, ASYM):
        fast, ref = TwinThrusterAllocator(specs), _generic(specs)
        lo, hi = fast.yaw_range_Nm()
        fast._r_range = ref._r_range = (lo * factor, hi * factor)
        rng = random.Random(11)
        for _ in range(300):
            u = rng.uniform(-300.0, 300.0)
            for r in (lo * factor, hi * factor, 1e9, -1e9, rng.uniform(lo, hi) * factor):
                assert _same(fast.allocate(u, r), ref.allocate(u, r)), (u, r, factor)
