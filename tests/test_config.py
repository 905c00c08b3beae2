"""Configuration files: hydroservo.config.load_config and Config."""

from __future__ import annotations

from dataclasses import fields

import pytest

import hydroservo as hs

from hydroservo import FOFA, LOFC, PID, ConfigError, PlantParams
from hydroservo.config import Config, SimulationSettings, allowed_keys, load_config


def write(tmp_path, text, name="cfg.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def changed_fields(obj, reference):
    return {f.name for f in fields(obj) if getattr(obj, f.name) != getattr(reference, f.name)}


def test_default_is_the_project_defaults():
    cfg = Config.default()
    assert cfg.plant == PlantParams()
    assert cfg.fofa == FOFA() and cfg.lofc == LOFC() and cfg.pid == PID()
    assert cfg.simulation == SimulationSettings()
    assert cfg.configuration == "default"
    assert cfg.controllers == {"fofa": FOFA(), "lofc": LOFC(), "pid": PID(), "pidff": hs.PIDFF()}


def test_valid_file_overrides_exactly_the_given_fields(tmp_path):
    path = write(tmp_path, """
[plant]
B = 80.0
m = 45          # an integer is a real number

[fofa]
gamma = [1e-3, 2e4, 3e3]
discretisation = "euler"

[pid]
kp = 12.5

[simulation]
dt = 1e-3
duration = 3.0
noise_std = 1e-6
seed = 7
""")
    cfg = load_config(path)
    assert cfg.plant == PlantParams(B=80.0, m=45.0)
    assert changed_fields(cfg.plant, PlantParams()) == {"B", "m"}
    assert cfg.fofa.gamma == (1e-3, 2e4, 3e3) and isinstance(cfg.fofa.gamma, tuple)
    # a [plant] table designs the controllers for it; the tables' keys apply on the design
    assert cfg.design.for_plant and cfg.nominal == cfg.plant
    assert changed_fields(cfg.fofa, FOFA.for_plant(cfg.plant)) == {"gamma", "discretisation"}
    assert cfg.lofc == LOFC.for_plant(cfg.plant)
    assert changed_fields(cfg.pid, PID.for_plant(cfg.plant)) == {"kp"}
    assert changed_fields(cfg.simulation, SimulationSettings()) == {"dt", "duration", "noise_std", "seed"}
    assert cfg.simulation.simulate_kwargs() == {
        "duration": 3.0, "dt": 1e-3, "noise_std": 1e-6, "pressure_noise_std": 0.0, "seed": 7, "delay_samples": 0,
        "substeps": None, "disturbance": "paper", "position_limit": 10.0, "steady_window": 5.0, "arithmetic": "exact",
        "tracking_bound": None,
    }
    assert cfg.source == str(path)


def test_empty_file_is_the_defaults(tmp_path):
    assert load_config(write(tmp_path, "# nothing\n")) == Config.from_dict({}, source=str(tmp_path / "cfg.toml"))
    assert load_config(write(tmp_path, "")).controllers == Config.default().controllers


def test_allowed_keys_follow_the_dataclasses():
    # [plant]: the paper plant's fields, then those the other registered plant models add
    assert allowed_keys("plant") == tuple(f.name for f in fields(PlantParams)) + ("tau_v", "p_min")
    assert allowed_keys("fofa") == tuple(f.name for f in fields(FOFA))
    assert "discretisation" in allowed_keys("lofc") and "omega0" in allowed_keys("lofc")
    assert allowed_keys("pid") == ("reach_time", "kp", "ki", "kd", "tau_d", "u_max")
    # [simulation]: every RunSettings field (one declaration), then the table's own three
    from hydroservo.simulation.settings import RunSettings

    assert allowed_keys("simulation") == tuple(f.name for f in fields(RunSettings)) + (
        "configuration", "seed", "plant_model")
    assert set(allowed_keys("simulation")) >= {
        "dt", "duration", "noise_std", "pressure_noise_std", "seed", "substeps", "configuration", "disturbance",
        "delay_samples", "plant_model", "x0_offset", "position_limit", "steady_window",
    }


def test_plant_model_selects_the_plant_class(tmp_path):
    cfg = load_config(write(tmp_path, """
[plant]
tau_v = 2e-3
B = 50.0
[simulation]
plant_model = "servo_valve"
"""))
    assert cfg.plant == hs.ServoValvePlantParams(tau_v=2e-3, B=50.0)
    with pytest.raises(ConfigError, match=r"plant\.tau_v is a parameter of the plant model 'servo_valve'"):
        load_config(write(tmp_path, "[plant]\ntau_v = 2e-3\n"))
    with pytest.raises(ConfigError, match=r"simulation\.plant_model = 'spool'"):
        load_config(write(tmp_path, "[simulation]\nplant_model = 'spool'\n"))


def test_paper_configuration_gives_paper_literal_bases(tmp_path):
    cfg = load_config(write(tmp_path, '[simulation]\nconfiguration = "paper"\n'))
    assert cfg.fofa == FOFA.paper_literal()
    assert cfg.lofc == LOFC.paper_literal()
    assert cfg.pid == PID.paper_literal()


def test_overrides_apply_on_the_paper_base(tmp_path):
    cfg = load_config(write(tmp_path, '[simulation]\nconfiguration = "paper"\n[fofa]\nk1 = 90\n'))
    assert cfg.fofa == FOFA.paper_literal().replace(k1=90.0)


def test_with_simulation_switches_base_and_keeps_overrides(tmp_path):
    cfg = load_config(write(tmp_path, "[fofa]\nk1 = 90\n[pid]\nkp = 3\n"))
    paper = cfg.with_simulation(configuration="paper", duration=2.0)
    assert paper.fofa == FOFA.paper_literal().replace(k1=90.0)
    assert paper.pid == PID.paper_literal().replace(kp=3.0)
    assert paper.lofc == LOFC.paper_literal()
    assert paper.simulation.duration == 2.0
    assert cfg.with_simulation(dt=1e-3).fofa is cfg.fofa


def test_disturbance_none(tmp_path):
    cfg = load_config(write(tmp_path, '[simulation]\ndisturbance = "none"\n'))
    assert cfg.simulation.simulate_kwargs()["disturbance"] is None


def test_simulate_kwargs_carry_every_run_setting_that_simulate_takes(tmp_path):
    """Read from the declarations, not listed: a field added to RunSettings reaches simulate, and
    the one simulate does not take (x0_offset) is refused where it would be lost."""
    import inspect

    from hydroservo import RunSettings, simulate
    from hydroservo.fields import field_specs

    cfg = load_config(write(tmp_path, "[simulation]\nduration = 0.01\ntracking_bound = 0.02\n"))
    kwargs = cfg.simulation.simulate_kwargs()
    assert set(kwargs) == (set(field_specs(RunSettings)) - {"x0_offset"}) | {"seed"}
    assert set(kwargs) <= set(inspect.signature(simulate).parameters)
    assert kwargs["tracking_bound"] == 0.02
    assert simulate(cfg.plant, cfg.fofa, "sine2", **kwargs).status == "ok"
    offset = load_config(write(tmp_path, "[simulation]\nx0_offset = 0.01\n"))
    with pytest.raises(ConfigError, match=r"x0_offset = 0\.01 .*Scenario"):
        offset.simulation.simulate_kwargs()
    assert offset.simulation.run_settings().x0_offset == 0.01


def error_of(tmp_path, text) -> str:
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert isinstance(info.value, ValueError)
    message = str(info.value)
    assert str(path) in message
    return message


def test_unknown_table(tmp_path):
    message = error_of(tmp_path, "[plnat]\nm = 1\n")
    assert "[plnat]" in message and "[plant]" in message and "[simulation]" in message
    assert "did you mean [plant]" in message


def test_top_level_key_outside_a_table(tmp_path):
    message = error_of(tmp_path, "B = 80.0\n")
    assert "B = 80.0" in message and "[plant]" in message


def test_unknown_key_lists_allowed_and_suggests(tmp_path):
    message = error_of(tmp_path, "[fofa]\ngama = [1, 2, 3]\n")
    assert "fofa.gama" in message
    assert "did you mean 'gamma'" in message
    for key in allowed_keys("fofa"):
        assert key in message


def test_unknown_key_suggestion_is_case_insensitive(tmp_path):
    message = error_of(tmp_path, "[plant]\nBETA_E = 1e9\n")
    assert "plant.BETA_E" in message and "did you mean 'beta_e'" in message


@pytest.mark.parametrize(
    "text, expected",
    [
        ('[plant]\nm = "heavy"\n', ["plant.m", "'heavy'", "real number"]),  # wrong type
        ("[fofa]\nallow_nonpositive_theta1 = 1\n", ["fofa.allow_nonpositive_theta1", "True or False"]),
        ("[plant]\nm = -1\n", ["plant.m", "-1", "> 0"]),  # bad value: key, value and bound
        ("[lofc]\ngamma = [1.0, 2.0]\n", ["lofc.gamma", "3"]),  # wrong vector length
        ("[fofa]\ntheta0 = [0.1, 50.0, 1.0]\n", ["fofa.theta0[1]", "50.0", "theta_min"]),  # outside bounds
        ('[fofa]\ndiscretisation = { kind = "euler" }\n', ["fofa.discretisation"]),  # table as a value
    ],
    ids=["wrong type", "wrong type of bool", "bad value", "vector length", "theta0 outside", "table as value"],
)
def test_bad_values_name_the_key(tmp_path, text, expected):
    message = error_of(tmp_path, text)
    for piece in expected:
        assert piece in message


def test_bad_simulation_values(tmp_path):
    assert "simulation.configuration" in error_of(tmp_path, '[simulation]\nconfiguration = "papr"\n')
    assert "simulation.disturbance" in error_of(tmp_path, '[simulation]\ndisturbance = 0\n')
    message = error_of(tmp_path, "[simulation]\nduration = 1.0001\n")
    assert "simulation.duration" in message and "multiple of dt" in message
    assert "simulation.seed" in error_of(tmp_path, "[simulation]\nseed = -1\n")
    assert "simulation.substeps" in error_of(tmp_path, "[simulation]\nsubsteps = 0.5\n")


def test_override_that_does_not_fit_the_new_base(tmp_path):
    # θ0[0] = 0.005 is inside the paper's bounds [-1, 10] but not the default's [0.01, 10].
    path = write(tmp_path, '[simulation]\nconfiguration = "paper"\n[fofa]\ntheta0 = [0.005, 200, 1]\n')
    cfg = load_config(path)
    assert cfg.fofa.theta0 == (0.005, 200.0, 1.0)
    with pytest.raises(ConfigError) as info:
        cfg.with_simulation(configuration="default")
    assert "fofa.theta0[0]" in str(info.value) and str(path) in str(info.value)


def test_toml_syntax_error_names_the_file(tmp_path):
    message = error_of(tmp_path, "[plant\nm = 1\n")
    assert "TOML" in message and "line 1" in message


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="missing.toml"):
        load_config(tmp_path / "missing.toml")


def test_config_is_frozen():
    cfg = Config.default()
    with pytest.raises(AttributeError):
        cfg.plant = PlantParams(m=1.0)
