"""Tests of pneuma.robot.model.params and ._param: every parameter is documented and immutable."""

from __future__ import annotations

import dataclasses

import pytest
from pneuma.robot.model._param import ParamRecord, iter_params, param, unit_of
from pneuma.robot.model.params import NOMINAL, RobotParams


def all_dataclass_instances(obj, path="NOMINAL"):
    """Every parameter dataclass in the tree (groups and nested values like SliderCrank)."""
    yield path, obj
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            yield from all_dataclass_instances(value, f"{path}.{f.name}")


def leaf_names(obj, path=""):
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        full = f"{path}.{f.name}" if path else f.name
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            yield from leaf_names(value, full)
        else:
            yield full


RECORDS = list(iter_params(NOMINAL))


def test_iter_params_yields_every_leaf_once():
    """iter_params walks the whole tree: one record per leaf field, none twice."""
    names = [f"{r.group}.{r.name}" for r in RECORDS]
    assert len(names) == len(set(names))
    assert sorted(names) == sorted(leaf_names(NOMINAL))
    assert all(isinstance(r, ParamRecord) for r in RECORDS)


@pytest.mark.parametrize("record", RECORDS, ids=[f"{r.group}.{r.name}" for r in RECORDS])
def test_every_parameter_has_a_source_and_a_unit(record):
    """Each parameter states where its value comes from (non-blank) and its unit from its suffix."""
    assert isinstance(record.source, str) and record.source.strip()
    assert record.unit == unit_of(record.name)
    assert record.unit


def test_sources_cite_the_seeds():
    """The sources cite all three seed papers (000 forceps, 001 grasper, 002 arm), each in its group."""
    by_top = {}
    for r in RECORDS:
        by_top.setdefault(r.group.split(".")[0], []).append(r.source)
    assert any("seed 002" in s for s in by_top["arm"])
    assert any("seed 000" in s for s in by_top["forceps"])
    assert any("seed 001" in s for s in by_top["grasper"])


@pytest.mark.parametrize(
    ("path", "obj"), list(all_dataclass_instances(NOMINAL)), ids=lambda v: v if isinstance(v, str) else ""
)
def test_parameter_dataclasses_are_frozen(path, obj):
    """Assigning to any field of any parameter dataclass raises FrozenInstanceError."""
    name = dataclasses.fields(obj)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(obj, name, getattr(obj, name))


def test_replace_gives_a_perturbed_copy_and_leaves_nominal_alone(nominal_params):
    """dataclasses.replace makes a perturbed copy (the plant's use); the nominal set is unchanged
    and equal to a freshly built RobotParams()."""
    assert nominal_params is NOMINAL
    geo = dataclasses.replace(nominal_params.arm.geometry, L1_m=0.31)
    perturbed = dataclasses.replace(nominal_params, arm=dataclasses.replace(nominal_params.arm, geometry=geo))
    assert perturbed.arm.geometry.L1_m == 0.31
    assert nominal_params.arm.geometry.L1_m != 0.31
    assert perturbed != nominal_params
    assert RobotParams() == nominal_params


@pytest.mark.parametrize(
    ("name", "unit"),
    [
        ("C1_nm_s_per_rad", "N m s/rad"),  # the longest suffix wins over "_rad"
        ("qd_max_rad_s", "rad/s"),
        ("I0z_kg_m2", "kg m^2"),
        ("g_m_per_s2", "m/s^2"),
        ("k_s_n_per_m", "N/m"),
        ("D1_nm", "N m"),
        ("L1_m", "m"),
        ("m_kg", "kg"),
        ("mu_1", "1"),
        ("bellows_max_pressure_pa", "Pa"),
    ],
)
def test_unit_of_decodes_suffixes(name, unit):
    """unit_of maps a name's suffix to its unit, the longest matching suffix first."""
    assert unit_of(name) == unit


@pytest.mark.parametrize("name", ["alpha", "L1", "gain_x", ""])
def test_unit_of_raises_without_a_unit_suffix(name):
    """A name without a known unit suffix is an error that lists the known suffixes."""
    with pytest.raises(ValueError, match="no unit suffix"):
        unit_of(name)


def test_iter_params_refuses_an_undocumented_parameter():
    """A leaf declared without param() (no source) makes iter_params raise, naming it."""

    @dataclasses.dataclass(frozen=True)
    class Bad:
        ok_m: float = param(1.0, "documented")
        bare_m: float = 2.0

    with pytest.raises(ValueError, match="bare_m"):
        list(iter_params(Bad()))


def test_param_turns_lists_into_tuples():
    """param() stores a list default as a tuple, so a frozen dataclass stays hashable and immutable."""

    @dataclasses.dataclass(frozen=True)
    class P:
        q_rad: tuple = param([1.0, 2.0], "test")

    assert P().q_rad == (1.0, 2.0)
    assert dataclasses.fields(P)[0].metadata["source"] == "test"
