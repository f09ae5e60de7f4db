"""Case spec validation (fosc.spec): resolved flow state and every rejected input."""
from __future__ import annotations

import copy
import math
import tomllib

import pytest

from fosc.errors import FoscError
from fosc.spec import (apply_overrides, cases_dir, load_spec, packaged_cases, resolve_case_path,
                       validate_spec)


@pytest.fixture(scope="module")
def anf():
    return load_spec("anf")


@pytest.fixture()
def anf_data():
    return tomllib.loads((cases_dir() / "anf.toml").read_text())


def rejected(data=None, spec=None, **overrides) -> str:
    with pytest.raises(FoscError) as info:
        if data is not None:
            validate_spec(data)
        else:
            apply_overrides(spec, **overrides)
    assert info.value.exit_code == 2
    return info.value.message


def test_packaged_specs_all_validate():
    names = set(packaged_cases())
    assert {"anf", "plate", "cone", "smoke"} <= names
    for name in names:
        spec = load_spec(name)
        assert spec.flow_state().velocity > 0


def test_anf_condition_gives_516_97_m_s(anf):
    flow = anf.flow_state()
    assert flow.velocity == pytest.approx(516.97, rel=1e-3)
    assert flow.T == pytest.approx(306.11 / (1 + 0.2 * 1.96**2), rel=1e-12)
    assert flow.p == pytest.approx(22753 * (1 + 0.2 * 1.96**2) ** -3.5, rel=1e-12)
    assert flow.rho == pytest.approx(flow.p / (287.05 * flow.T), rel=1e-12)
    assert flow.mach == 1.96


def test_anf_reference_and_motion(anf):
    d = 0.03175
    assert anf.reference.length == d
    assert anf.reference_area() == pytest.approx(math.pi * d * d / 4, rel=1e-12)
    assert anf.reference.pivot == pytest.approx((6.1 * d, 0.0, 0.0))
    assert anf.reduced_frequency == pytest.approx(0.0898, rel=1e-12)
    assert anf.frequency_hz == pytest.approx(465.57, rel=1e-3)
    m = anf.motion
    assert (m.amplitude_deg, m.cycles, m.steps_per_cycle, m.transient_cycles) == (1.0, 3, 50, 1)
    assert anf.mesh.level == "medium"


def test_smoke_spec_is_small():
    s = load_spec("smoke")
    assert s.mesh.level == "tiny"
    assert (s.motion.cycles, s.motion.steps_per_cycle, s.motion.transient_cycles) == (2, 12, 1)


def test_plate_static_condition():
    s = load_spec("plate")
    flow = s.flow_state()
    assert flow.velocity == pytest.approx(1.96 * math.sqrt(1.4 * 287.05 * flow.T), rel=1e-12)
    assert s.reference.pivot == pytest.approx((0.25, 0.0, 0.0))
    assert s.motion.amplitude_deg == 0.5 and s.motion.reduced_frequency == 0.05


def test_frequency_hz_instead_of_k(anf):
    s = apply_overrides(anf, frequency=465.57)
    assert s.motion.reduced_frequency is None
    assert s.reduced_frequency == pytest.approx(0.0898, rel=1e-3)


def test_overrides_revalidate_and_keep_the_rest(anf):
    s = apply_overrides(anf, alpha=45, amplitude=2, k=0.05, cycles=4, steps_per_cycle=64, level="tiny")
    assert (s.motion.alpha_deg, s.motion.amplitude_deg, s.motion.cycles) == (45, 2, 4)
    assert s.motion.steps_per_cycle == 64 and s.mesh.level == "tiny"
    assert s.reduced_frequency == pytest.approx(0.05)
    assert anf.motion.alpha_deg == 0.0  # the original is unchanged
    assert apply_overrides(anf) is anf


def test_alpha_out_of_range_rejected(anf):
    msg = rejected(spec=anf, alpha=95)
    assert "alpha_deg" in msg and "90" in msg and "--alpha" in msg
    assert "alpha_deg" in rejected(spec=anf, alpha=-91)


@pytest.mark.parametrize("amplitude", [0, 12, -1])
def test_amplitude_out_of_range_rejected(anf, amplitude):
    msg = rejected(spec=anf, amplitude=amplitude)
    assert "amplitude_deg" in msg and "10" in msg


def test_steps_per_cycle_below_8_rejected(anf):
    msg = rejected(spec=anf, steps_per_cycle=4)
    assert "steps_per_cycle" in msg and "8" in msg


def test_unknown_mode_rejected(anf):
    msg = rejected(spec=anf, mode="roll")
    assert "mode" in msg and "roll" in msg and "pitch" in msg


def test_unknown_mode_in_file_rejected(anf_data):
    anf_data["motion"]["mode"] = "yaw"
    assert "motion.mode" in rejected(anf_data)


@pytest.mark.parametrize("table", ["body", "flow", "reference", "motion", "mesh", "solver"])
def test_unknown_toml_key_rejected(anf_data, table):
    anf_data[table]["frobnicate"] = 1
    msg = rejected(anf_data)
    assert f"{table}.frobnicate" in msg and "unknown key" in msg


def test_unknown_top_level_table_rejected(anf_data):
    anf_data["output"] = {"dir": "x"}
    assert "output" in rejected(anf_data)


def test_unknown_solver_setting_rejected(anf_data):
    anf_data["solver"]["settings"]["cfl"] = 3
    msg = rejected(anf_data)
    assert "solver.settings.cfl" in msg


def test_bad_solver_setting_value_rejected(anf_data):
    anf_data["solver"]["settings"]["order"] = 3
    assert "solver.settings.order" in rejected(anf_data)


def test_unknown_solver_rejected(anf):
    msg = rejected(spec=anf, solver="fluent")
    assert "solver" in msg and "fluent" in msg and "bundled" in msg


def test_missing_mesh_rejected(anf_data):
    del anf_data["mesh"]
    msg = rejected(anf_data)
    assert "mesh" in msg and "missing" in msg


def test_missing_mesh_level_rejected(anf_data):
    anf_data["mesh"] = {}
    assert "mesh.level" in rejected(anf_data)


def test_unknown_mesh_level_rejected(anf):
    msg = rejected(spec=anf, level="huge")
    assert "mesh.level" in msg and "medium" in msg


def test_inconsistent_velocity_rejected(anf_data):
    anf_data["flow"]["velocity"] = 530.0
    msg = rejected(anf_data)
    assert "flow.velocity" in msg and "516.9" in msg


def test_velocity_within_half_percent_accepted(anf_data):
    anf_data["flow"]["velocity"] = 516.97 * 1.004
    validate_spec(anf_data)


def test_both_or_no_frequency_rejected(anf_data):
    data = copy.deepcopy(anf_data)
    data["motion"]["frequency_hz"] = 465.0
    assert "reduced_frequency" in rejected(data) and "frequency_hz" in rejected(data)
    del anf_data["motion"]["reduced_frequency"]
    assert "frequency_hz" in rejected(anf_data)


def test_transient_not_below_cycles_rejected(anf):
    msg = rejected(spec=anf, cycles=1)
    assert "transient_cycles" in msg and "cycles" in msg


def test_flow_needs_one_complete_condition(anf_data):
    anf_data["flow"]["pressure"] = 1000.0  # static p with total conditions: ambiguous
    assert "flow" in rejected(anf_data)
    del anf_data["flow"]["total_pressure"], anf_data["flow"]["total_temperature"]
    assert "temperature" in rejected(anf_data)  # p without T


def test_moment_point_exactly_one_form(anf_data):
    anf_data["reference"]["moment_point"] = [0.19, 0.0, 0.0]
    assert "moment_point" in rejected(anf_data)
    del anf_data["reference"]["moment_point"], anf_data["reference"]["moment_point_cal"]
    assert "moment_point" in rejected(anf_data)


def test_unknown_body_rejected(anf_data):
    anf_data["body"]["kind"] = "sphere"
    msg = rejected(anf_data)
    assert "body.kind" in msg and "anf" in msg


def test_unknown_body_param_rejected(anf_data):
    pytest.importorskip("fosc.mesh.anf")
    anf_data["body"]["params"] = {"nosecone": 3}
    assert "nosecone" in rejected(anf_data)


def test_boundary_condition_type_checked(anf_data):
    anf_data["solver"]["boundary_conditions"] = {"wall": "noslip"}
    assert "solver.boundary_conditions.wall" in rejected(anf_data)


def test_boundary_conditions_default_by_marker_name(anf):
    assert anf.boundary_conditions(["wall", "symmetry", "farfield", "outflow"]) == {
        "wall": "wall", "symmetry": "symmetry", "farfield": "farfield", "outflow": "outflow"}
    with pytest.raises(FoscError, match="fins"):
        anf.boundary_conditions(["fins"])


def test_the_bundled_solver_takes_the_exit_plane_as_a_characteristic_far_field(anf):
    # docs/solver.md "The exit plane"; OpenFOAM's far field is a fixed free stream, so it keeps `outflow`
    from fosc.adapter import adapter_class
    markers = ["wall", "symmetry", "farfield", "outflow"]
    assert anf.boundary_conditions(markers, adapter_class("bundled").default_boundary_conditions)["outflow"] == "farfield"
    assert anf.boundary_conditions(markers, adapter_class("openfoam").default_boundary_conditions)["outflow"] == "outflow"
    # the case spec's rule comes first
    own = anf.model_copy(deep=True)
    own.solver.boundary_conditions["outflow"] = "outflow"
    assert own.boundary_conditions(markers, adapter_class("bundled").default_boundary_conditions)["outflow"] == "outflow"


def test_missing_case_file_rejected(tmp_path):
    with pytest.raises(FoscError, match="not found") as info:
        resolve_case_path(tmp_path / "nope.toml")
    assert info.value.exit_code == 2


def test_invalid_toml_rejected(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[body\nkind = 'anf'\n")
    with pytest.raises(FoscError, match="TOML"):
        load_spec(bad)


def test_spec_json_round_trips(anf):
    import json

    again = validate_spec(json.loads(anf.to_json()))
    assert again.to_json() == anf.to_json()
