"""Every config value is checked when the file is loaded, with the file and line."""

import pytest

from mousesim.config import ConfigError
from mousesim.runner import MissionConfig, load_config

BAD_VALUES = [
    # (file text, line at fault, words the message must hold)
    ("[firmware]\nwall_limit_pwm = -25\n", 2, "wall_limit_pwm"),
    ("[firmware]\nwall_kp = nan\n", 2, "finite"),
    ("[firmware]\nenc_ki = -1.0\n", 2, "enc_ki"),
    ("[firmware]\ncelebration_s = -1\n", 2, "celebration_s"),
    ("[firmware.geometry]\ncell_m = 0.09\n", 1, "cannot be set"),
    ("[halfsize]\nbase_pwm = 300\n", 2, "base_pwm"),
    ("[halfsize]\nturn_pwm = 10\n", 1, "min_pwm"),
    ("[run]\ntime_limit_s = inf\n", 2, "finite"),
    ("[run]\nbutton_delay_s = nan\n", 2, "finite"),
    ("[sim]\nbattery_voltage = inf\n", 2, "finite"),
    ("[sim]\ntyre_friction = 1e9\n", 2, "tyre_friction"),
    ("[sim]\nbattery_resistance_ohm = nan\n", 2, "finite"),
    ("[sim]\nwheel_radius_spread = 0.5\n", 2, "wheel_radius_spread"),
    ("[sim]\n\nbacklash_deg = -1\n", 3, "backlash_deg"),
    ("[sim.maze]\nwall_offset_mm = -1\n", 2, "wall_offset_mm"),
    ("[sim.maze]\ngap_mm = inf\n", 2, "finite"),
    ("[sim.maze]\npanel_cells = 0\n", 2, "panel_cells"),
    ("[sim]\nmaze = { reflectance_spread = 2 }\n", 2, "reflectance_spread"),
    ("[sim]\nphysics_period_s = 1e-7\n", 2, "physics_period_s"),
    ("[sim.tof]\nnoise_scale = 1e9\n", 2, "noise_scale"),
    ("[sim.tof]\nbias_mm = -inf\n", 2, "finite"),
    ("[sim.tof]\nsensors = []\n", 2, "needs front"),
    ("[sim.tof]\nsensors = ['front', 'left', 'right', 'left']\n", 2, "once"),
    ("[sim.tof]\nfront_part = 'vl9'\n", 2, "front_part"),
    ("[sim.tof]\nside_part = 'x'\n", 2, "side_part"),
    # keys written dotted, inline or quoted are found at their line
    ("# tuned\nsim.tof.noise_scale = inf\n", 2, "finite"),
    ("[sim]\ntof = { bias_mm = nan }\n", 2, "finite"),
    ('[sim.tof]\n"dropout_probability" = 2.0\n', 2, "dropout_probability"),
    ("\n[[run]]\ntime_limit_s = 1\n", 2, "must be a table"),
]


@pytest.mark.parametrize("text, line, words", BAD_VALUES)
def test_a_bad_value_is_refused_with_its_file_and_line(tmp_path, text, line, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    error = caught.value
    assert error.path == str(path)
    assert error.where == f"line {line}"
    assert words in error.message


def test_values_at_the_edges_of_their_ranges_are_accepted(tmp_path):
    path = tmp_path / "edge.toml"
    path.write_text("[run]\nbutton_delay_s = 0\n[sim]\nphysics_period_s = 0.0005\n"
                    "control_period_s = 0.002\n[sim.tof]\nnoise_scale = 0\n"
                    "dropout_probability = 1.0\n[firmware]\nheading_trust = 1.0\n")
    config = load_config(path)
    assert config.sim.steps_per_control == 4
    assert config.sim.tof.dropout_probability == 1.0


def test_a_named_world_is_the_base_a_config_file_applies_on_top_of(tmp_path):
    from mousesim.worlds import WORLDS

    assert load_config(None, "ideal").sim.tof.rays == 1  # ideal: the config's defaults
    assert load_config(None, "ideal") == MissionConfig()
    assert load_config(None) == load_config(None, "contest")  # the default world
    contest = load_config(None, "contest")
    for key, value in WORLDS["contest"]["sim"]["tof"].items():
        assert getattr(contest.sim.tof, key) == value, key
    path = tmp_path / "mine.toml"
    path.write_text("[sim.tof]\nrays = 1\n[firmware]\nbase_pwm = 80\n")
    mine = load_config(path, "contest")
    assert mine.sim.tof.rays == 1 and mine.sim.tof.latency is True
    assert mine.firmware.base_pwm == 80
