"""A scene's CPU seconds per stage, as the pipeline measures and logs them (what docs/scale.md's
cost per scene is read from): a scene builder and a renderer that burn known CPU."""

import dataclasses
import io
import json
import time

import numpy as np

from datagen.dataset.shards import ViewData, iter_shard, shard_name
from datagen.pipeline import work
from datagen.pipeline.events import SceneDone, from_line, to_line
from datagen.pipeline.progress import Progress
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room, scene_seed
from datagen.spec import CameraSpec, Material, SceneSpec, look_at_cam2world

RECIPE = recipe_from_dict({
    "name": "cpu-stages", "seed": 11, "scenes": 1, "scenes_per_shard": 1,
    "room": {"types": {"bedroom": 1.0}, "area_m2": {"bedroom": [9.0, 10.0]},
             "apartment_prob": 0.0, "clutter": [0.0, 0.0]},
    "cameras": {"views": 2, "width": 24, "height": 16, "rigs": {"arc": 1.0}},
})


GREY = Material(base_color=(0.5, 0.5, 0.5), noise_color=(0.4, 0.4, 0.4), noise_scale_m=0.1,
                roughness=0.6)


def burn(seconds: float) -> float:
    """Spin this process's CPU for about ``seconds``; the CPU seconds spent."""
    c0 = time.process_time()
    while time.process_time() - c0 < seconds:
        pass
    return time.process_time() - c0


def burning_build_scene(recipe, index):
    """0.2 CPU-s of scene building; an empty box room seen by two cameras."""
    burn(0.2)
    K = np.array([[20.0, 0.0, 12.0], [0.0, 20.0, 8.0], [0.0, 0.0, 1.0]])
    cameras = [CameraSpec(f"v{k:02d}", 24, 16, K, look_at_cam2world(np.array([x, -1.0, 1.5]),
                                                                    np.array([0.0, 1.0, 1.0])))
               for k, x in enumerate((-0.5, 0.5))]
    room = box_room((4.0, 4.0, 2.6), GREY, GREY, GREY, 100.0, (1.0, 1.0, 1.0))
    return SceneSpec(index=index, seed=scene_seed(recipe.seed, index), room=room, persons=[],
                     cameras=cameras)


@dataclasses.dataclass
class PassTimings:
    build_s: float = 0.0
    rgb_cpu_s: float = 0.0
    data_cpu_s: float = 0.0


class BurningRenderer:
    """0.3 CPU-s of scene build, 0.4 of RGB and 0.1 of data passes per scene; 2 m everywhere."""

    def __init__(self) -> None:
        self.timings = PassTimings()

    def render(self, spec):
        burn(0.3)
        self.timings.rgb_cpu_s += burn(0.4)
        self.timings.data_cpu_s += burn(0.1)
        return [ViewData(name=c.name, rgb=np.full((c.height, c.width, 3), 128, np.uint8),
                         depth=np.full((c.height, c.width), 2.0, np.float32),
                         inst=np.zeros((c.height, c.width), np.uint16),
                         body=np.zeros((c.height, c.width), np.uint16),
                         dp=np.zeros((c.height, c.width, 6), np.float32))
                for c in spec.cameras]


def test_scene_cpu_seconds_are_split_by_stage_and_logged(tmp_path, monkeypatch):
    monkeypatch.setattr(work, "build_scene", burning_build_scene)
    sent = []
    work.render_shard(RECIPE, tmp_path, 0, BurningRenderer(), sent.append)
    (done,) = [e for e in sent if isinstance(e, SceneDone)]
    cpu = done.cpu_s
    assert set(cpu) == {"spec", "blender", "rgb", "data", "read", "record", "write"}
    assert abs(cpu["spec"] - 0.2) < 0.05
    assert abs(cpu["rgb"] - 0.4) < 0.05 and abs(cpu["data"] - 0.1) < 0.05
    assert abs(cpu["blender"] - 0.3) < 0.1, "the rest of the render call is the scene build"
    assert cpu["read"] == 0.0, "a stage the renderer does not time costs nothing"
    assert from_line(to_line(done)) == done
    (scene,) = iter_shard(tmp_path / shard_name(0))
    assert len(scene.views) == 2

    progress = Progress(1, log_dir=tmp_path / "logs", stream=io.StringIO())
    progress.scene_done(index=done.scene, views=done.views, seconds=done.seconds,
                        cpu_s=done.cpu_s)
    (entry,) = [json.loads(line) for line in (tmp_path / "logs" / "scenes.jsonl").open()]
    assert entry["cpu_s"] == cpu
