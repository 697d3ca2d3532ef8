"""ControllerConfig: every field checked by its type and range, the error naming the field and the value."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controller import ControllerConfig
from controller.errors import ConfigError

FIELDS = {f.name: f for f in dataclasses.fields(ControllerConfig)}
NUMERIC = [n for n, f in FIELDS.items() if f.type in ("float", "int")]
VECTORS = [n for n, f in FIELDS.items() if str(f.type).startswith("tuple")]
BOOLS = [n for n, f in FIELDS.items() if f.type == "bool"]
CHOICES = [n for n, f in FIELDS.items() if f.type == "str"]


def test_every_field_has_a_checked_type():
    assert set(NUMERIC) | set(VECTORS) | set(BOOLS) | set(CHOICES) == set(FIELDS)


@pytest.mark.parametrize("name", CHOICES)
@pytest.mark.parametrize("bad", ["no-such-choice", 1, None, True])
def test_a_choice_field_refuses_other_values_naming_them(name, bad):
    with pytest.raises(ConfigError, match=rf"ControllerConfig\.{name} must be one of .*got {bad!r}"):
        ControllerConfig(**{name: bad})


@pytest.mark.parametrize(
    "changes",
    [
        {"manipulability_gain": "1"},
        {"manipulability_gain": None},
        {"fallback_scale": "0.5"},
        {"position_limit_margin": None},
    ],
)
def test_issue_11_reproducer_3_names_the_field(changes):
    ((name, value),) = changes.items()
    with pytest.raises(ConfigError, match=rf"ControllerConfig\.{name} must be a number, got {value!r}"):
        ControllerConfig(**changes)


@pytest.mark.parametrize("name", NUMERIC + VECTORS)
@pytest.mark.parametrize("bad", ["1", None, True, np.bool_(False), [1.0, "x"], object()])
def test_a_numeric_field_refuses_non_numbers_and_booleans(name, bad):
    with pytest.raises(ConfigError, match=rf"ControllerConfig\.{name}"):
        ControllerConfig(**{name: bad})


@pytest.mark.parametrize("name", NUMERIC + VECTORS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_numeric_field_refuses_non_finite_values(name, bad):
    with pytest.raises(ConfigError, match=rf"ControllerConfig\.{name} must be (finite|an integer)"):
        ControllerConfig(**{name: bad})


@pytest.mark.parametrize("name", NUMERIC + VECTORS)
def test_numpy_scalars_are_accepted_and_stored_as_python_numbers(name):
    default = getattr(ControllerConfig(), name)
    kind = int if FIELDS[name].type == "int" else float
    value = default[0] if isinstance(default, tuple) else default
    cast = np.int64 if kind is int else np.float32
    config = ControllerConfig(**{name: cast(value)})
    stored = getattr(config, name)
    items = stored if isinstance(stored, tuple) else (stored,)
    assert all(type(v) is kind for v in items)
    assert items[0] == pytest.approx(float(value), rel=1e-6)


@pytest.mark.parametrize("name", BOOLS)
def test_a_bool_field_takes_only_booleans(name):
    assert getattr(ControllerConfig(**{name: np.bool_(True)}), name) is True
    for bad in (1, 0.0, "True", None):
        with pytest.raises(ConfigError, match=rf"ControllerConfig\.{name} must be a bool, got {bad!r}"):
            ControllerConfig(**{name: bad})


@pytest.mark.parametrize(
    "name, bad",
    [
        ("gain_translation", 0.0),
        ("gain_orientation", -1.0),
        ("qp1_slack_weight", 1e13),
        ("joint_velocity_weight", 0.0),
        ("vkc_posture_gain", -0.1),
        ("manipulability_gain", -1.0),
        ("velocity_limit_scale", 1.5),
        ("velocity_limit_scale", 0.0),
        ("position_limit_margin", -0.01),
        ("eps_abs", 0.0),
        ("max_iter", 0),
        ("fallback_scale", 1.1),
        ("base_weight", (1.0, -1.0, 1.0)),
        ("admittance_damping", 0.0),
        ("admittance_mass", -1.0),
        ("admittance_mass", (20.0, 20.0, 20.0, 5.0, 5.0, 1e13)),
        ("reference_twist_limit", (10.0, 0.0)),
    ],
)
def test_out_of_range_values_are_refused_with_field_and_value(name, bad):
    with pytest.raises(ConfigError, match=rf"ControllerConfig\.{name} must be finite and in .*got"):
        ControllerConfig(**{name: bad})


def test_vectors_take_one_number_or_their_length_and_integers_take_integral_numbers():
    assert ControllerConfig(base_weight=2).base_weight == (2.0, 2.0, 2.0)
    assert ControllerConfig(vkc_weight=np.arange(1.0, 7.0)).vkc_weight == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    with pytest.raises(ConfigError, match=r"ControllerConfig\.base_weight must be a number or 3 numbers"):
        ControllerConfig(base_weight=(1.0, 2.0))
    with pytest.raises(ConfigError, match=r"ControllerConfig\.base_weight must be a number or 3 numbers"):
        ControllerConfig(base_weight="abc")
    assert ControllerConfig(max_iter=1e3).max_iter == 1000
    with pytest.raises(ConfigError, match=r"ControllerConfig\.max_iter must be an integer, got 2\.5"):
        ControllerConfig(max_iter=2.5)


def test_replace_validates_and_names_unknown_fields():
    with pytest.raises(ConfigError, match=r"ControllerConfig\.eps_rel must be a number, got 'x'"):
        ControllerConfig().replace(eps_rel="x")
    with pytest.raises(ConfigError, match="has no field 'gain'"):
        ControllerConfig().replace(gain=1.0)


def test_given_fields_are_those_passed_and_every_field_of_a_derived_config():
    import copy
    import dataclasses
    import pickle

    c = ControllerConfig(2.0, backend="python")
    assert c.given_fields() == {"gain_translation", "backend"}
    assert ControllerConfig().given_fields() == frozenset()
    every = {f.name for f in dataclasses.fields(ControllerConfig)}
    assert c.replace(max_iter=10).given_fields() == every == dataclasses.replace(c).given_fields()
    assert pickle.loads(pickle.dumps(c)).given_fields() == c.given_fields() == copy.deepcopy(c).given_fields()
    assert c == ControllerConfig(2.0, backend="python", vkc_posture_gain=0.0)  # not part of equality


def test_the_admittance_mass_is_six_masses_and_zero_is_the_paper_s_pure_damper():
    assert ControllerConfig().admittance_mass == (0.0,) * 6  # the paper's (19): no mass
    assert ControllerConfig(admittance_mass=20).admittance_mass == (20.0,) * 6
    assert ControllerConfig(admittance_mass=np.zeros(6)).admittance_mass == (0.0,) * 6  # 0 is allowed (closed)
    with pytest.raises(ConfigError, match=r"ControllerConfig\.admittance_mass must be a number or 6 numbers"):
        ControllerConfig(admittance_mass=(20.0, 5.0))


def test_every_field_is_declared_core_solver_or_python_only():
    """config.FIELD_USE is the one list of who consumes each field: a new field must be declared there (a QP field
    the compiled core does not read would otherwise be ignored by it silently)."""
    from controller.config import FIELD_NAMES, FIELD_USE

    undeclared = sorted(FIELD_NAMES - FIELD_USE.keys())
    assert not undeclared, f"ControllerConfig fields in no category of config.FIELD_USE: {undeclared}"
    assert not FIELD_USE.keys() - FIELD_NAMES
    assert set(FIELD_USE.values()) <= {"core", "solver", "python"}


def test_the_solver_fields_are_the_ones_the_solver_settings_read():
    from controller.config import FIELD_USE
    from controller.qp import solver_settings

    base = solver_settings(ControllerConfig())
    changed = {name for name in FIELD_USE if solver_settings(ControllerConfig(**{name: _another_value(name)})) != base}
    assert changed == {n for n, use in FIELD_USE.items() if use == "solver"}


def _another_value(name: str):
    """A valid value of field ``name`` other than its default."""
    default = getattr(ControllerConfig(), name)
    if isinstance(default, bool):
        return not default
    if isinstance(default, str):
        from controller.config import _CHOICES

        return next(c for c in _CHOICES[name] if c != default)
    if isinstance(default, tuple):
        return tuple(0.5 * v for v in default)
    return type(default)(default * 0.5) if default else 0.5
