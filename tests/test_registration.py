"""Every catalogued task is registered, passes Gymnasium's env checker; every controller loads."""

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env

import interaction_bench
from interaction_bench.catalog import CONTROLLERS, TASKS, _load, controller_spec


@pytest.mark.parametrize("spec", TASKS, ids=lambda s: s.name)
def test_every_registered_task_passes_check_env(spec):
    assert spec.id in gymnasium.registry
    env = gymnasium.make(spec.id)
    check_env(env.unwrapped, skip_render_check=True)
    assert hasattr(env.unwrapped, "model") and hasattr(env.unwrapped, "data")
    assert env.unwrapped.task_info["control_period_s"] > 0
    env.close()


@pytest.mark.parametrize("spec", CONTROLLERS, ids=lambda s: s.name)
def test_every_catalogued_controller_loads_and_follows_the_protocol(spec):
    cls = _load(spec.entry_point)
    controller = cls(**spec.default_options)
    assert isinstance(controller, interaction_bench.Controller)
    for task in spec.tasks:
        assert controller_spec(f"interaction_bench/{task}", spec.name) is spec


def test_unknown_names_give_clear_errors():
    with pytest.raises(ValueError, match="unknown task"):
        controller_spec("interaction_bench/Nope-v0", "pcac")
    with pytest.raises(ValueError, match="unknown controller"):
        controller_spec("interaction_bench/SpacecraftSampling-v0", "nope")
