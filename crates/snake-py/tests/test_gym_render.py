"""Rendering of the Gymnasium envs: ``render_mode="rgb_array"`` frames
drawn by snake-cli animate's code (the body where the state puts it,
checked pixel by pixel against link positions computed here from the
chain), ``"human"`` through matplotlib, gymnasium's RecordVideo and
stable-baselines3-style ``gym.make(..., render_mode="rgb_array")``."""

import math
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import snake_rs  # noqa: E402
from snake_rs.gym import SnakeEnv, SnakeVectorEnv  # noqa: E402

BODY = (30, 120, 50)


def link_positions(state, n, l):
    """Link CMs from the chain x_(i+1) = x_i + l (cos θ_i + cos θ_(i+1)),
    shifted to mean (px, py) (the model's kinematics, written again)."""
    theta = state[:n]
    x, y = [0.0], [0.0]
    for i in range(n - 1):
        x.append(x[-1] + l * (math.cos(theta[i]) + math.cos(theta[i + 1])))
        y.append(y[-1] + l * (math.sin(theta[i]) + math.sin(theta[i + 1])))
    dx, dy = state[n] - np.mean(x), state[n + 1] - np.mean(y)
    return [v + dx for v in x], [v + dy for v in y]


def test_rgb_array_frames_show_the_body_where_the_state_puts_it():
    env = SnakeEnv(render_mode="rgb_array")
    env.reset(seed=3)
    for _ in range(10):
        env.step(env.action_space.sample())
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    state = env.state
    n, l = 5, 0.14
    xs, ys = link_positions(state, n, l)
    # The view: centred on the CM, three robot lengths (4.2 m) across.
    scale = 480 / max(3 * 2 * n * l, 2.0)
    for x, y in zip(xs, ys):
        col = 240 + (x - state[n]) * scale
        row = 240 - (y - state[n + 1]) * scale
        assert tuple(frame[int(round(row)), int(round(col))]) == BODY, (row, col)
    body = np.all(frame == BODY, axis=-1).sum()
    assert 50 < body < 5000
    # Moving on changes the picture.
    for _ in range(10):
        env.step(env.action_space.sample())
    assert not np.array_equal(frame, env.render())


def test_no_render_mode_renders_nothing_and_a_bad_one_is_refused():
    env = SnakeEnv()
    env.reset(seed=0)
    assert env.render() is None
    with pytest.raises(ValueError, match="rgb_array"):
        SnakeEnv(render_mode="rgb")


def test_gym_make_with_rgb_array_as_make_vec_env_asks():
    env = gymnasium.make("snake_rs/SnakeGoal-v0", render_mode="rgb_array")
    env.reset(seed=1)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.shape == (480, 480, 3)
    env.close()


def test_human_mode_draws_with_matplotlib(monkeypatch):
    pytest.importorskip("matplotlib")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    import matplotlib

    matplotlib.use("Agg", force=True)
    env = SnakeEnv(render_mode="human")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env.reset(seed=0)
        assert env.step(env.action_space.sample())[0].shape == env.observation_space.shape
        assert env.render() is None
    assert env._renderer._image is not None
    env.close()


def test_record_video_writes_a_video(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        gymnasium.make("snake_rs/Snake-v0", render_mode="rgb_array", max_episode_steps=20),
        str(tmp_path),
        episode_trigger=lambda e: True,
        disable_logger=True,
    )
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    assert list(tmp_path.glob("*.mp4"))


def test_vector_env_renders_one_frame_per_env():
    envs = SnakeVectorEnv(3, render_mode="rgb_array")
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 3 and all(f.shape == (480, 480, 3) for f in frames)


def test_render_frame_refuses_non_finite_input():
    state = [0.0] * 14
    with pytest.raises(ValueError, match="finite"):
        snake_rs._native._render_frame(state[:-1] + [math.nan], 0.14, [])
    with pytest.raises(ValueError, match="2n"):
        snake_rs._native._render_frame([0.0] * 7, 0.14, [])


PEG = (190, 190, 190)


def test_a_frame_draws_the_pegs_and_walls_under_the_camera():
    """A peg 0.8 m beside the start and a wall 1.5 m below it are inside the
    4.2-m view: the frame has the pegs' colour at the peg's centre, a
    grey solid side below the wall's edge and the white floor above it;
    without the world the same pixels are the floor's."""
    peg, wall_y = (0.3, 0.8), -1.5
    env = SnakeEnv(
        render_mode="rgb_array",
        obstacles=[{"center": peg, "radius": 0.1}],
        walls=[{"point": (0.0, wall_y), "normal": (0.0, 1.0)}],
    )
    env.reset(seed=0)
    frame = env.render()
    n = 5
    state = env.state
    scale = 480 / max(3 * 2 * n * 0.14, 2.0)

    def pixel(x, y):
        col = 240 + (x - state[n]) * scale
        row = 240 - (y - state[n + 1]) * scale
        return tuple(frame[int(round(row)), int(round(col))])

    assert pixel(*peg) == PEG
    # 2 px inside the peg's rim as well, and the floor just outside it.
    assert pixel(peg[0] + 0.1 - 2 / scale, peg[1]) == PEG
    assert pixel(peg[0] + 0.1 + 4 / scale, peg[1]) != PEG
    below = pixel(-1.3, wall_y - 0.2)
    assert below[0] == below[1] == below[2] and 150 < below[0] < 230, below
    assert pixel(-1.3, wall_y + 0.2) == (255, 255, 255)
    plain = SnakeEnv(render_mode="rgb_array")
    plain.reset(seed=0)
    bare = plain.render()
    row = int(round(240 - (peg[1] - state[n + 1]) * scale))
    col = int(round(240 + (peg[0] - state[n]) * scale))
    assert tuple(bare[row, col]) == (255, 255, 255)
