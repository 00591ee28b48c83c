import numpy as np

from training.evaluate import joints_at_frame


def test_a_moving_person_is_scored_against_the_joints_of_the_frame_shown():
    still = {"id": 1, "joints3d": np.zeros((23, 3)).tolist()}
    moving = {"id": 2, "joints3d": np.zeros((23, 3)).tolist(),
              "frames": [{"frame": f, "position": [0.0, 0.0], "joints3d": np.full((23, 3), f).tolist()}
                         for f in range(3)]}
    assert (joints_at_frame(still, 2) == 0).all()
    assert (joints_at_frame(moving, 1) == 1).all() and (joints_at_frame(moving, 0) == 0).all()
    assert (joints_at_frame(moving, 7) == 2).all()  # past the clip: its last frame
