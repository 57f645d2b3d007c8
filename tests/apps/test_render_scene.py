"""The render scene: what is added to a copy of the model at render time, and what is not."""

from __future__ import annotations

import mujoco
import numpy as np

from sclerp_qp import robots
from sclerp_qp.apps.door import seed_task
from sclerp_qp.apps.door_scene import default_scene
from sclerp_qp.apps.render import BACKGROUND, scene_model
from sclerp_qp.robot.obstacles import Sphere


def geom_names(model: mujoco.MjModel) -> set[str]:
    return {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(model.ngeom)}


def test_a_floor_base_marker_goals_and_obstacles_are_added_to_a_copy():
    arm = robots.panda()
    goals = [arm.fk(arm.q_home), arm.fk(arm.q_home + 0.2)]
    model = scene_model(arm.spec, arm.ee_site, goals, obstacles=[Sphere((0.4, 0, 0.6), 0.05)])
    names = geom_names(model)
    assert {"render_floor", "render_base", "render_ee", "render_obstacle1"} <= names
    assert {f"render_goal{k}_{a}" for k in (1, 2) for a in "xyz"} <= names
    assert model.nq == arm.model.nq and model.njnt == arm.model.njnt  # qpos keeps its layout
    added = [g for g in range(model.ngeom) if model.geom(g).name.startswith("render_")]
    assert all(model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in added)
    assert "render_floor" not in geom_names(arm.model)  # the robot's own model is untouched
    sky = [t for t in range(model.ntex) if model.tex(t).name == "render_sky"]
    assert sky and min(BACKGROUND[1]) > 0.7  # a light background


def test_the_door_leaf_is_translucent_and_its_floor_kept():
    scene = default_scene()
    spec = mujoco.MjSpec.from_file(str(scene.path))
    model = scene_model(spec, scene.ee_site, seed_task().goals, translucent=("door_leaf",))
    assert "render_floor" not in geom_names(model)  # the scene has its own floor
    assert model.geom("door_leaf").rgba[3] < 1.0 == scene.model.geom("door_leaf").rgba[3]
    base = model.geom("render_base")
    np.testing.assert_allclose(base.pos[:2], 0.0, atol=1e-9)  # under the first joint
