"""The plant as a whole (pneuma.sim.plant): reproducibility, model mismatch, tube delays, the
environment elements, hand guiding and input checking."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from _simtools import CENTRE_V, centre
from pneuma.robot.model import arm as arm_model
from pneuma.robot.model import forceps as forceps_model
from pneuma.robot.model import pivot as pivot_model
from pneuma.robot.model.params import NOMINAL
from pneuma.sim import kernel
from pneuma.sim import layout as lay
from pneuma.sim.mismatch import PERTURBED, perturb
from pneuma.sim.plant import Plant
from pneuma.sim.world import (
    AbdominalWall,
    Environment,
    ForcepsJig,
    GripperObject,
    IntegratorConfig,
    Mismatch,
)

EXACT = Mismatch(scale=0.0)
TICK_S = IntegratorConfig().tick_s


def _exact_plant(**kw: Any) -> Plant:
    return Plant(mismatch=EXACT, noise=False, **kw)


def _frame_arrays(frame: Any) -> dict[str, np.ndarray]:
    return {f.name: np.asarray(getattr(frame, f.name)) for f in dataclasses.fields(frame)}


# ------------------------------------------------------------------------ determinism
def _commands(n: int, seed: int = 11) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(CENTRE_V + rng.normal(0.0, 1.5, size=(n, lay.N_ACT)), 0.0, 10.0)


def test_same_seeds_give_bit_identical_runs() -> None:
    """Two plants with the same mismatch and sensor seeds, fed the same commands, read and move
    identically to the last bit (runs can be replayed)."""
    a = Plant(mismatch=Mismatch(scale=0.1, seed=5), sensor_seed=7)
    b = Plant(mismatch=Mismatch(scale=0.1, seed=5), sensor_seed=7)
    for u in _commands(150):
        fa, fb = a.step(u), b.step(u)
        for name, va in _frame_arrays(fa).items():
            assert np.array_equal(va, _frame_arrays(fb)[name]), name
    for name, va in _frame_arrays(a.truth()).items():
        assert np.array_equal(va, _frame_arrays(b.truth())[name]), name


def test_sensor_seed_changes_the_noise_but_not_the_physics() -> None:
    """A different sensor seed draws different noise, and the noise never feeds back into the
    plant: the truth stays bit-identical."""
    a = Plant(mismatch=Mismatch(scale=0.1, seed=5), sensor_seed=7)
    b = Plant(mismatch=Mismatch(scale=0.1, seed=5), sensor_seed=8)
    differ = 0
    for u in _commands(50):
        fa, fb = a.step(u), b.step(u)
        differ += int(not np.array_equal(fa.pressure_gauge_pa, fb.pressure_gauge_pa))
        differ += int(not np.array_equal(fa.arm_pot_rad, fb.arm_pot_rad))
    assert differ == 100
    for name, va in _frame_arrays(a.truth()).items():
        assert np.array_equal(va, _frame_arrays(b.truth())[name]), name


def test_mismatch_seed_changes_the_plant() -> None:
    """Different mismatch seeds are different plants: their trajectories part."""
    a = Plant(mismatch=Mismatch(scale=0.1, seed=1), noise=False)
    b = Plant(mismatch=Mismatch(scale=0.1, seed=2), noise=False)
    for u in _commands(100):
        a.step(u)
        b.step(u)
    assert not np.array_equal(a.truth().pressure_pa, b.truth().pressure_pa)


# ------------------------------------------------------------------------ mismatch
def _leaves(obj: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted path, value) of every leaf parameter of a parameter tree."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            yield from _leaves(getattr(obj, f.name), f"{prefix}{f.name}.")
    else:
        yield prefix[:-1], obj


def _within(nominal: Any, got: Any, scale: float) -> bool:
    nom, val = np.atleast_1d(np.asarray(nominal, float)), np.atleast_1d(np.asarray(got, float))
    lo, hi = (
        np.minimum((1 - scale) * nom, (1 + scale) * nom),
        np.maximum((1 - scale) * nom, (1 + scale) * nom),
    )
    return bool(np.all(val >= lo - 1e-15) and np.all(val <= hi + 1e-15))


def test_mismatch_perturbs_physical_parameters_by_at_most_its_scale() -> None:
    """Mismatch(scale=0.1) moves each perturbed physical parameter by at most 10 % (and most of
    them by something), and leaves every other parameter, the geometry first, exactly nominal."""
    plant = Plant(mismatch=Mismatch(scale=0.1, seed=3))
    nominal = dict(_leaves(NOMINAL))
    got = dict(_leaves(plant.params))
    assert nominal.keys() == got.keys()
    changed = 0
    for path, value in got.items():
        if path in PERTURBED:
            assert _within(nominal[path], value, 0.1), (path, nominal[path], value)
            changed += int(value != nominal[path])
        else:
            assert value == nominal[path], path
    assert changed >= len(PERTURBED) - 1
    assert plant.params.arm.geometry == NOMINAL.arm.geometry
    assert plant.params.forceps.l1_m == NOMINAL.forceps.l1_m
    assert plant.params.forceps.l2_m == NOMINAL.forceps.l2_m
    assert plant.params.sensors == NOMINAL.sensors
    # the kernel runs on the perturbed values
    assert plant.P[0, lay.K_C] == plant.params.pneumatics.arm.valve_conductance_m3_per_s_pa[0]
    assert plant.P[9, lay.K_C] == plant.params.pneumatics.grasper.valve_conductance_m3_per_s_pa


def test_zero_mismatch_is_the_nominal_model() -> None:
    """scale 0 is a perfect model: every parameter equals the nominal one, whatever the seed."""
    for seed in (0, 1, 99):
        assert perturb(NOMINAL, Mismatch(scale=0.0, seed=seed)) == NOMINAL
    assert Plant(mismatch=EXACT).params == NOMINAL


def test_mismatch_is_reproducible_and_seeded() -> None:
    """The same seed draws the same plant; another seed another one."""
    assert perturb(NOMINAL, Mismatch(0.1, 4)) == perturb(NOMINAL, Mismatch(0.1, 4))
    assert perturb(NOMINAL, Mismatch(0.1, 4)) != perturb(NOMINAL, Mismatch(0.1, 5))


@pytest.mark.parametrize("scale", (-0.1, 1.0, 1.5))
def test_mismatch_scale_outside_unit_interval_is_refused(scale: float) -> None:
    """A scale of 1 or more could make a mass or a conductance zero or negative."""
    with pytest.raises(ValueError, match="scale"):
        perturb(NOMINAL, Mismatch(scale=scale))


# ------------------------------------------------------------------------ tube delays
DELAYS = {
    6: NOMINAL.pneumatics.forceps.tube.delay_s,
    1: NOMINAL.pneumatics.arm.tube.delay_s,
    lay.SLAVE: NOMINAL.pneumatics.grasper.tube.delay_s,
}


@pytest.mark.parametrize("act", sorted(DELAYS))
def test_valve_step_reaches_the_chamber_after_the_tube_delay(act: int) -> None:
    """A step of one valve's command changes nothing in its chambers for the tube's transport
    delay (forceps 6 ms, arm 3 ms, grasper 1 ms: whole 1 ms ticks), then starts to."""
    delay_ticks = round(DELAYS[act] / TICK_S)
    ref, test = _exact_plant(), _exact_plant()
    u = centre()
    stepped = u.copy()
    stepped[act] = 8.0
    for tick in range(1, delay_ticks + 3):
        ref.step(u)
        test.step(stepped)
        same = np.array_equal(ref.truth().pressure_pa[act], test.truth().pressure_pa[act])
        if tick <= delay_ticks:
            assert same, f"pressure moved at tick {tick}, before the {delay_ticks} ms delay"
        else:
            assert not same, f"pressure still unchanged at tick {tick}"
            # and the right way: chamber a fills (spool > 0: supply -> a)
            assert test.truth().pressure_pa[act, 0] > ref.truth().pressure_pa[act, 0]


# ------------------------------------------------------------------------ forceps jig
def test_forceps_jig_pushes_back_with_its_stiffness_times_the_penetration() -> None:
    """The jig is a plane of stiffness k: once the tip passes it (normal . tip > offset) the
    contact force is k x penetration along the normal (at rest, no damping force). Truth reports
    the force the tip applies to the jig, i.e. what the jig's force sensor reads: along +n."""
    jig = ForcepsJig(enabled=True, normal=(0.0, 0.0, 1.0), offset_m=2e-3)
    plant = _exact_plant(env=Environment(forceps_jig=jig))
    plant.step(centre())
    assert np.all(plant.truth().jig_force_n == 0.0)  # straight forceps: no contact
    u = centre()
    u[6] = 6.0  # chamber a of phi1: bends q1 (and the tip) toward +z
    for _ in range(1500):  # until chamber a has filled to supply and the tip rests on the jig
        plant.step(u)
    truth = plant.truth()
    assert truth.forceps_q_rad[0] > 0.0
    tip = forceps_model.tip_position(truth.forceps_q_rad, plant.params.forceps)
    depth = float(np.dot(jig.normal, tip) - jig.offset_m)
    assert depth > 0.0
    assert np.all(truth.forceps_phi_rad == plant.S[kernel.POS, 6:9])
    assert plant.S[kernel.VEL, 6] == pytest.approx(0.0, abs=1e-3)  # at rest against the jig
    f = truth.jig_force_n
    assert f[0] == 0.0 and f[1] == 0.0
    assert f[2] > 0.0
    assert f[2] == pytest.approx(jig.stiffness_n_per_m * depth, rel=1e-3, abs=1e-4)


# ------------------------------------------------------------------------ gripper object
def _closing_voltage() -> float:
    """Which side of the centre closes the grasper (x_s up), found by driving a free one."""
    moved = {}
    for v in (3.0, 7.0):
        plant = _exact_plant()
        x0 = plant.truth().grasper_x_s_m
        u = centre()
        u[lay.SLAVE] = v
        for _ in range(60):
            plant.step(u)
        moved[v] = plant.truth().grasper_x_s_m - x0
    closing = [v for v, dx in moved.items() if dx > 0]
    assert len(closing) == 1, moved
    assert moved[closing[0]] > 1e-4 and [dx for dx in moved.values() if dx < 0], moved
    return closing[0]


def _close_on(obj: GripperObject) -> Plant:
    """A plant whose grasper has closed on ``obj`` and come to rest."""
    v_close = _closing_voltage()
    assert v_close < CENTRE_V  # rod pulled (chamber b) closes, as layout.py documents
    plant = _exact_plant(env=Environment(gripper_object=obj))
    assert plant.truth().grasper_x_s_m < obj.contact_x_s_m
    plant.step(centre())
    assert plant.truth().grasper_torque_nm == 0.0  # not touching yet
    u = centre()
    u[lay.SLAVE] = v_close
    for _ in range(300):
        plant.step(u)
    assert plant.S[kernel.VEL, lay.SLAVE] == pytest.approx(0.0, abs=1e-9)
    return plant


@pytest.mark.parametrize("stiffness", (GripperObject().stiffness_nm_per_m, 300.0), ids=["object", "jig"])
def test_gripper_object_resists_with_its_spring_on_the_piston_travel(stiffness: float) -> None:
    """Seed 001 eq. (3): closing increases the piston travel x_s; past the contact the object
    answers tau_ext = K_o (x_s - x_contact) (at rest, no damping term). The soft object of seed 001
    Table 3 lets the piston close to its end; a stiff one (a force-sensor jig) stops it short."""
    obj = GripperObject(enabled=True, stiffness_nm_per_m=stiffness)
    plant = _close_on(obj)
    truth = plant.truth()
    assert truth.grasper_x_s_m > obj.contact_x_s_m
    expected = obj.stiffness_nm_per_m * (truth.grasper_x_s_m - obj.contact_x_s_m)
    assert truth.grasper_torque_nm == pytest.approx(expected, rel=1e-6, abs=1e-9)
    if stiffness > 100.0:
        assert truth.grasper_x_s_m < plant.P[lay.SLAVE, lay.K_PMAX]  # stopped by the jig, not the stroke


def test_gripper_at_rest_on_a_jig_carries_at_most_its_breakaway_friction() -> None:
    """At rest against a stiff jig, the piston's pneumatic force and the jig's reaction differ by
    no more than the static friction, 1.5 x 2 N: the rest is what the grasp torque must carry."""
    obj = GripperObject(enabled=True, stiffness_nm_per_m=300.0)
    plant = _close_on(obj)
    truth = plant.truth()
    pa, pb = truth.pressure_pa[lay.SLAVE]
    atm = plant.params.pneumatics.air.atmosphere_pa
    P = plant.P
    f_rod = P[lay.SLAVE, lay.K_AA] * (pa - atm) - P[lay.SLAVE, lay.K_AB] * (pb - atm)
    closing_force = -f_rod  # x_s = y_off - y: the rod force acts on x_s with dy/dx_s = -1
    r = plant.params.grasper.slave.r_m
    x = truth.grasper_x_s_m
    reaction = truth.grasper_torque_nm / math.sqrt(r * r - x * x)  # f = tau / J_s, J_s = dx/dphi
    dyn = plant.params.dynamics.grasper
    assert abs(closing_force - reaction) <= dyn.static_ratio_1 * dyn.slave_coulomb_n


# ------------------------------------------------------------------------ abdominal wall
NOMINAL_Q = np.asarray(NOMINAL.pivot.nominal_joints_rad)
RCM = pivot_model.default_rcm()


def _rcm_distance(q: np.ndarray) -> float:
    pose = arm_model.forward(q)
    return pivot_model.rcm_error_m(RCM, pose.p_base_tip, pose.R_base_tip)


def _wall_env(on: bool = True) -> Environment:
    return Environment(abdominal_wall=AbdominalWall(enabled=on, rcm_m=tuple(RCM)))


def test_wall_is_silent_when_the_shaft_passes_through_the_rcm() -> None:
    plant = _exact_plant(env=_wall_env())
    plant.step(centre())
    np.testing.assert_allclose(plant.truth().wall_force_n, 0.0, atol=1e-9)


@pytest.mark.parametrize(
    "dq",
    ([0.05, 0, 0, 0, 0, 0], [0, 0, 0, 0.1, 0, 0], [0, 0, 0, 0, 0.05, 0], [0, 0.03, -0.02, 0, 0, 0]),
)
def test_abdominal_wall_pushes_the_shaft_back_toward_the_rcm(dq: list[float]) -> None:
    """A lateral spring at the trocar: once the shaft is displaced off the RCM, the wall force is
    perpendicular to the shaft, points from the shaft to the RCM with k x distance, and its
    generalised force on the joints reduces the distance."""
    q = NOMINAL_Q + np.asarray(dq)
    plant = _exact_plant()
    plant.reset(q)
    plant.set_environment(_wall_env())
    plant.step(centre())  # the wall force is sampled at the start of the tick, at q
    f = plant.truth().wall_force_n
    pose = arm_model.forward(q)
    axis = arm_model.shaft_axis(pose.R_base_tip)
    to_rcm = RCM - pose.p_base_tip
    to_rcm -= np.dot(to_rcm, axis) * axis  # from the closest shaft point to the RCM
    dist = float(np.linalg.norm(to_rcm))
    assert dist == pytest.approx(_rcm_distance(q), rel=1e-9)
    assert dist > 1e-3
    assert abs(np.dot(f, axis)) <= 1e-9 * np.linalg.norm(f)
    np.testing.assert_allclose(f, 300.0 * to_rcm, rtol=1e-9, atol=1e-12)
    # the joint torques J^T f point downhill in the RCM distance
    h = 1e-7
    grad = np.array([(_rcm_distance(q + h * e) - _rcm_distance(q - h * e)) / (2 * h) for e in np.eye(6)])
    assert float(grad @ plant.ext[:6]) < 0.0


def test_abdominal_wall_keeps_a_displaced_arm_near_the_rcm() -> None:
    """The same displaced, unactuated arm drifts away from the RCM without the wall and stays
    closer to it with the wall."""
    q = NOMINAL_Q + np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    dist = {}
    for on in (True, False):
        plant = _exact_plant()
        plant.reset(q)
        plant.set_environment(_wall_env(on))
        for _ in range(300):
            plant.step(centre())
        dist[on] = _rcm_distance(plant.truth().arm_q_rad)
    assert dist[True] < 0.5 * dist[False]


def test_set_environment_honours_the_wall_update_period() -> None:
    """Switching the wall on with set_environment behaves as building the plant with that wall:
    a 1 ms update period samples the wall force every tick."""
    env = Environment(abdominal_wall=AbdominalWall(enabled=True, rcm_m=tuple(RCM), update_period_s=1e-3))
    q = NOMINAL_Q + np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    built, switched = _exact_plant(env=env), _exact_plant()
    built.reset(q)
    switched.reset(q)
    switched.set_environment(env)
    for tick in range(1, 7):
        built.step(centre())
        switched.step(centre())
        assert np.array_equal(built.truth().wall_force_n, switched.truth().wall_force_n), tick


# ------------------------------------------------------------------------ hand guiding
@pytest.mark.parametrize(
    "force",
    ([5.0, 0.0, 0.0], [-5.0, 0.0, 0.0], [0.0, 0.0, 5.0], [0.0, 0.0, -5.0], [0.0, 5.0, 0.0], [3.0, -3.0, 3.0]),
)
def test_hand_guide_force_moves_the_tip_along_it(force: list[float]) -> None:
    """A hand pushing the tool tip of the vented (unactuated) arm moves the tip with the force:
    compared with the same arm held by the same (damping) hand that does not push, the tip's extra
    displacement has a positive component along the force (J M^-1 J^T is positive definite), and
    mostly along it."""
    f = np.asarray(force)
    guided, alone = _exact_plant(), _exact_plant()
    for p in (guided, alone):
        p.set_vent(True)
    guided.set_hand_guide_force(f)
    alone.set_hand_guide_force(1e-9 * f)  # holding, not pushing
    for _ in range(30):
        guided.step(centre())
        alone.step(centre())
    d = (
        arm_model.forward(guided.truth().arm_q_rad).p_base_tip
        - arm_model.forward(alone.truth().arm_q_rad).p_base_tip
    )
    assert np.linalg.norm(d) > 1e-3
    cos = float(np.dot(d, f) / (np.linalg.norm(d) * np.linalg.norm(f)))
    assert cos > 0.4, (d, cos)


def test_releasing_the_hand_guide_removes_its_force_at_once() -> None:
    """Letting go of the instrument removes the hand's force from the next tick on."""
    plant = _exact_plant()
    plant.set_vent(True)
    plant.set_hand_guide_force(np.array([5.0, 0.0, 0.0]))
    for _ in range(3):
        plant.step(centre())
    assert np.any(plant.ext[:6] != 0.0)
    plant.set_hand_guide_force(np.zeros(3))
    plant.step(centre())
    assert np.all(plant.ext[:6] == 0.0), plant.ext[:6]


# ------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "bad",
    [
        np.full(lay.N_ACT, np.nan),
        np.r_[np.full(lay.N_ACT - 1, 5.0), np.inf],
        np.r_[np.full(lay.N_ACT - 1, 5.0), -np.inf],
        np.full(lay.N_ACT - 1, 5.0),
        np.full(lay.N_ACT + 1, 5.0),
        np.full((lay.N_ACT, 1), 5.0),
        np.float64(5.0),
    ],
    ids=["nan", "inf", "-inf", "short", "long", "column", "scalar"],
)
def test_step_refuses_a_bad_valve_command_and_keeps_its_state(bad: np.ndarray) -> None:
    """A NaN, an infinity or a wrong shape is refused with a ValueError that says what is
    expected, before anything in the plant changes."""
    plant = _exact_plant()
    plant.step(centre())
    S, tick, hist = plant.S.copy(), plant.tick, plant._hist.copy()
    with pytest.raises(ValueError, match="11 finite voltages"):
        plant.step(bad)
    assert np.array_equal(plant.S, S) and plant.tick == tick
    assert np.array_equal(plant._hist, hist)


def test_out_of_range_voltages_are_clipped_like_the_valve_driver() -> None:
    """Voltages outside 0-10 V are finite, so accepted, and act as the nearest end of the range."""
    a, b = _exact_plant(), _exact_plant()
    high, ten = centre(), centre()
    high[[0, 6, 9]] = (25.0, -3.0, 1e6)
    ten[[0, 6, 9]] = (10.0, 0.0, 10.0)
    for _ in range(10):
        a.step(high)
        b.step(ten)
    assert np.array_equal(a.S, b.S)


@pytest.mark.parametrize("closure", (1.5, -0.1, math.nan, math.inf))
def test_hand_grip_outside_zero_to_one_is_refused(closure: float) -> None:
    plant = _exact_plant()
    with pytest.raises(ValueError, match="grip closure"):
        plant.set_hand_grip(closure)


@pytest.mark.parametrize("force", ([1.0, 2.0], [np.nan, 0.0, 0.0], [0.0, np.inf, 0.0]))
def test_hand_guide_force_must_be_three_finite_newtons(force: list[float]) -> None:
    plant = _exact_plant()
    with pytest.raises(ValueError, match="3 finite"):
        plant.set_hand_guide_force(np.asarray(force))
