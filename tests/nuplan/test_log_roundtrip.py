"""Writer -> reader round trips, the devkit's scenario-listing semantics on writer-made logs,
and the writer's all-or-nothing output."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cafe_ad.nuplan.log_reader import LogDB
from cafe_ad.nuplan.log_writer import LogWriter, yaw_to_quaternion
from cafe_ad.nuplan.scenario import ScenarioConfig, window_index_matrix, window_indices, window_tokens
from cafe_ad.nuplan.schema import AGENT_TYPES, CATEGORY_NAMES, CATEGORY_TYPES, TRAFFIC_LIGHT_STRINGS

finite = st.floats(-1e9, 1e9, allow_nan=False)
maybe = st.one_of(st.none(), finite)
type_names = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=12)
roadblock_id = st.text("0123456789abcdef_", min_size=1, max_size=6)


@st.composite
def logs(draw) -> dict:
    """A small random log: frames with ego poses, boxes per frame, lights, scenes and tags."""
    n_frames = draw(st.integers(1, 6))
    n_scenes = draw(st.integers(1, 3))
    n_tracks = draw(st.integers(1, 4))
    boxes = draw(
        st.lists(
            st.tuples(
                st.integers(0, n_frames - 1),
                st.integers(0, n_tracks - 1),
                finite,
                finite,
                maybe,
                finite,
                finite,
                finite,
                finite,
                finite,
                finite,
            ),
            max_size=12,
        )
    )
    lights = draw(
        st.lists(
            st.tuples(
                st.integers(0, n_frames - 1),
                st.integers(-(2**40), 2**40),
                st.sampled_from(sorted(TRAFFIC_LIGHT_STRINGS)),
            ),
            max_size=8,
        )
    )
    tags = draw(st.lists(st.tuples(st.integers(0, n_frames - 1), type_names, st.booleans()), max_size=6))
    n_tokens = 2 * n_frames + n_scenes + n_tracks + len(boxes) + len(lights) + len(tags) + 3 + len(CATEGORY_NAMES)
    raw = draw(st.lists(st.binary(min_size=8, max_size=8), min_size=n_tokens, max_size=n_tokens, unique=True))
    tokens = iter(b.hex() for b in raw)
    take = lambda n: [next(tokens) for _ in range(n)]  # noqa: E731
    return {
        "log": next(tokens),
        "lidar": next(tokens),
        "frames": take(n_frames),
        "poses": take(n_frames),
        "scenes": take(n_scenes),
        "tracks": take(n_tracks),
        "box_tokens": take(len(boxes)),
        "light_tokens": take(len(lights)),
        "tag_tokens": take(len(tags)),
        "categories": take(len(CATEGORY_NAMES)),
        "timestamps": np.cumsum(draw(st.lists(st.integers(1, 10**7), min_size=n_frames, max_size=n_frames))),
        "ego": np.array(draw(st.lists(st.tuples(*[finite] * 6), min_size=n_frames, max_size=n_frames))),
        "yaw": np.array(draw(st.lists(st.floats(-10, 10), min_size=n_frames, max_size=n_frames))),
        "frame_scene": draw(st.lists(st.integers(0, n_scenes - 1), min_size=n_frames, max_size=n_frames)),
        "scene_names": draw(st.lists(type_names, min_size=n_scenes, max_size=n_scenes)),
        "roadblocks": draw(st.lists(st.lists(roadblock_id, max_size=4), min_size=n_scenes, max_size=n_scenes)),
        "goal": draw(
            st.lists(st.one_of(st.none(), st.integers(0, n_frames - 1)), min_size=n_scenes, max_size=n_scenes)
        ),
        "track_category": draw(st.lists(st.sampled_from(CATEGORY_NAMES), min_size=n_tracks, max_size=n_tracks)),
        "boxes": boxes,
        "lights": lights,
        "tags": tags,
    }


def _write(path: Path, g: dict) -> None:
    n = len(g["frames"])
    ego, zeros = g["ego"], np.zeros(n)
    qw, qx, qy, qz = yaw_to_quaternion(g["yaw"])
    cats = dict(zip(CATEGORY_NAMES, g["categories"]))
    bx = list(zip(*g["boxes"])) if g["boxes"] else [[]] * 11
    with LogWriter(path) as w:
        w.write_log(
            token=g["log"],
            vehicle_name="v",
            date="2021-01-01",
            timestamp=0,
            logfile="f",
            location="loc",
            map_version="us-ma-boston",
        )
        w.write_lidar(token=g["lidar"], log_token=g["log"], model="m", translation=[0, 0, 0], rotation=[1, 0, 0, 0])
        w.write_categories(cats)
        w.write_scenes(
            token=g["scenes"],
            log_token=g["log"],
            name=g["scene_names"],
            goal_ego_pose_token=[None if i is None else g["poses"][i] for i in g["goal"]],
            roadblock_ids=g["roadblocks"],
        )
        # Streamed in two chunks, as the generator does.
        for part in (slice(0, n // 2), slice(n // 2, n)):
            w.write_ego_poses(
                token=g["poses"][part],
                timestamp=g["timestamps"][part],
                x=ego[part, 0],
                y=ego[part, 1],
                z=zeros[part],
                qw=qw[part],
                qx=qx[part],
                qy=qy[part],
                qz=qz[part],
                vx=ego[part, 2],
                vy=ego[part, 3],
                vz=zeros[part],
                acceleration_x=ego[part, 4],
                acceleration_y=ego[part, 5],
                acceleration_z=zeros[part],
                angular_rate_x=zeros[part],
                angular_rate_y=zeros[part],
                angular_rate_z=zeros[part],
                epsg=32619,
                log_token=g["log"],
            )
            w.write_lidar_pcs(
                token=g["frames"][part],
                next_token=[None] * len(g["frames"][part]),
                prev_token=[None] * len(g["frames"][part]),
                ego_pose_token=g["poses"][part],
                lidar_token=g["lidar"],
                scene_token=[g["scenes"][s] for s in g["frame_scene"][part]],
                filename=["f"] * len(g["frames"][part]),
                timestamp=g["timestamps"][part],
            )
        w.write_tracks(
            token=g["tracks"],
            category_token=[cats[c] for c in g["track_category"]],
            width=[1.0] * len(g["tracks"]),
            length=[2.0] * len(g["tracks"]),
            height=[3.0] * len(g["tracks"]),
        )
        w.write_lidar_boxes(
            token=g["box_tokens"],
            lidar_pc_token=[g["frames"][f] for f in bx[0]],
            track_token=[g["tracks"][t] for t in bx[1]],
            next_token=[None] * len(bx[0]),
            prev_token=[None] * len(bx[0]),
            x=bx[2],
            y=bx[3],
            z=bx[4],
            yaw=bx[5],
            width=bx[6],
            length=bx[7],
            height=bx[8],
            vx=bx[9],
            vy=bx[10],
            vz=[0.0] * len(bx[0]),
            confidence=[1.0] * len(bx[0]),
        )
        w.write_traffic_lights(
            token=g["light_tokens"],
            lidar_pc_token=[g["frames"][f] for f, _, _ in g["lights"]],
            lane_connector_id=[i for _, i, _ in g["lights"]],
            status=[s for _, _, s in g["lights"]],
        )
        w.write_scenario_tags(
            token=g["tag_tokens"],
            lidar_pc_token=[g["frames"][f] for f, _, _ in g["tags"]],
            type=[t for _, t, _ in g["tags"]],
            agent_track_token=[g["tracks"][0] if a else None for _, _, a in g["tags"]],
        )


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(logs())
def test_round_trip(g: dict) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "rt.db"
        _write(path, g)
        with LogDB(path) as db:
            assert db.log.token == g["log"] and db.map_name == "us-ma-boston"
            ego = db.ego_poses_all()
            assert ego.token.tolist() == g["frames"]
            assert ego.timestamp_us.tolist() == g["timestamps"].tolist()
            got = np.stack([ego.x, ego.y, ego.vx, ego.vy, ego.ax, ego.ay], axis=1)
            np.testing.assert_array_equal(got, g["ego"])
            np.testing.assert_allclose(np.cos(ego.heading - g["yaw"]), 1.0, atol=1e-9)
            assert ego.scene_token.tolist() == [g["scenes"][s] for s in g["frame_scene"]]

            objs = db.tracked_objects_for(g["frames"])
            want = sorted(range(len(g["boxes"])), key=lambda k: g["boxes"][k][0])  # by frame, then row order
            assert objs.token.tolist() == [g["box_tokens"][k] for k in want]
            assert objs.frame.tolist() == [g["boxes"][k][0] for k in want]
            for k, row in zip(want, range(len(objs))):
                f, t, x, y, z, yaw, wd, ln, ht, vx, vy = g["boxes"][k]
                kind = CATEGORY_TYPES[g["track_category"][t]]
                assert objs.track_token[row] == g["tracks"][t] and objs.category[row] == int(kind)
                assert (objs.x[row], objs.y[row], objs.heading[row]) == (x, y, yaw)
                assert (objs.width[row], objs.length[row], objs.height[row]) == (wd, ln, ht)
                assert np.isnan(objs.z[row]) if z is None else objs.z[row] == z
                moving = kind in AGENT_TYPES
                assert (objs.vx[row], objs.vy[row]) == ((vx, vy) if moving else (0.0, 0.0))

            lights = db.traffic_lights_for(g["frames"])
            order = sorted(range(len(g["lights"])), key=lambda k: g["lights"][k][0])
            assert lights.lane_connector_id.tolist() == [g["lights"][k][1] for k in order]
            assert lights.status.tolist() == [int(TRAFFIC_LIGHT_STRINGS[g["lights"][k][2]]) for k in order]

            scenes = {s.token: s for s in db.scenes()}
            for i, tok in enumerate(g["scenes"]):
                assert scenes[tok].name == g["scene_names"][i]
                assert scenes[tok].roadblock_ids == g["roadblocks"][i]
                goal = g["goal"][i]
                if goal is None:
                    assert scenes[tok].goal is None
                else:
                    assert scenes[tok].goal[:2] == tuple(g["ego"][goal, :2])
            for f, tok in enumerate(g["frames"]):
                assert db.roadblock_ids(tok) == g["roadblocks"][g["frame_scene"][f]]
                goal = g["goal"][g["frame_scene"][f]]
                assert (db.mission_goal(tok) is None) == (goal is None)

            tags = db.all_tags()
            want_tags = [(g["frames"][f], t, g["tracks"][0] if a else None) for f, t, a in g["tags"]]
            got_tags = sorted(zip(tags.lidar_pc_token, tags.type, tags.agent_track_token), key=str)
            assert got_tags == sorted(want_tags, key=str)


# --- scenario listing semantics (get_scenarios_from_db) --------------------------------------
SCENE_NAMES = ("scene-b", "scene-f", "scene-a", "scene-d", "scene-g", "scene-c", "scene-e")  # written out of order
VALID_BY_NAME = ("scene-c", "scene-d", "scene-e")  # rows 3..n-2 of the name order
FRAMES_PER_SCENE = 400  # 20 s at 20 Hz


@pytest.fixture
def seven_scene_log(log_builder):
    def frame_in(scene: str, k: int) -> int:
        return SCENE_NAMES.index(scene) * FRAMES_PER_SCENE + k

    tags = {
        frame_in("scene-d", 200): ["stationary", "following_lane_with_lead", "zz_unknown_type"],
        frame_in("scene-c", 10): ["high_magnitude_speed"],
        frame_in("scene-a", 5): ["stationary"],  # invalid scene: never listed
    }
    return log_builder(scene_names=SCENE_NAMES, frames_per_scene=FRAMES_PER_SCENE, n_agents=2, tags=tags), frame_in


def test_listing_without_filter_has_every_frame_of_valid_scenes(seven_scene_log) -> None:
    built, frame_in = seven_scene_log
    with LogDB(built.path) as db:
        rows = db.scenarios()
    valid = [SCENE_NAMES.index(s) for s in VALID_BY_NAME]
    want = np.flatnonzero(np.isin(built.frame_scene, valid))
    assert rows.token.tolist() == built.frame_tokens[want].tolist()  # ordered by timestamp
    assert np.all(np.diff(rows.timestamp_us) > 0)
    typed = {t: s for t, s in zip(rows.token, rows.scenario_type) if s is not None}
    # MAX(type) over every tag of the frame, unknown type strings included.
    assert typed == {
        built.frame_tokens[frame_in("scene-d", 200)]: "zz_unknown_type",
        built.frame_tokens[frame_in("scene-c", 10)]: "high_magnitude_speed",
    }
    assert set(rows.map_name) == {"us-nv-las-vegas-strip"}


def test_listing_with_type_filter_uses_max_of_allowed_tags(seven_scene_log) -> None:
    built, frame_in = seven_scene_log
    with LogDB(built.path) as db:
        rows = db.scenarios(types=["stationary", "following_lane_with_lead"])
        assert rows.token.tolist() == [built.frame_tokens[frame_in("scene-d", 200)]]
        assert rows.scenario_type.tolist() == ["stationary"]
        both = db.scenarios(types=["stationary", "high_magnitude_speed"])
        assert both.scenario_type.tolist() == ["stationary", "high_magnitude_speed"]  # by timestamp: d before c
        only = db.scenarios(
            types=["stationary", "high_magnitude_speed"], tokens=[built.frame_tokens[frame_in("scene-c", 10)]]
        )
        assert only.scenario_type.tolist() == ["high_magnitude_speed"]
        assert len(db.scenarios(map_names=["us-ma-boston"])) == 0
        # Scenes whose index % 3 == 0 have no goal pose (see conftest): scene-b (0), scene-d (3), scene-e (6).
        kept = db.scenarios(remove_invalid_goals=True)
        scene_of = dict(zip(built.frame_tokens, built.frame_scene))
        assert {SCENE_NAMES[scene_of[t]] for t in kept.token} == {"scene-c"}


def test_window_is_15s_at_10hz(seven_scene_log) -> None:
    """The shipped mapping: 15 s from -3 s, ratio 0.5. Frames fall exactly on start and end
    (50 ms spacing), so the devkit's inclusive range holds 301 frames and keeps 151."""
    built, frame_in = seven_scene_log
    cfg = ScenarioConfig(duration_s=15.0, offset_s=-3.0, subsample_ratio=0.5)
    anchor = frame_in("scene-d", 200)
    with LogDB(built.path) as db:
        tokens = db.window_tokens(built.frame_tokens[anchor], cfg.duration_s, cfg.offset_s, cfg.subsample_ratio)
        assert len(tokens) == 151
        assert tokens == built.frame_tokens[anchor - 60 : anchor + 241 : 2].tolist()
        # Off-grid start: 300 frames in range, 150 kept.
        shifted = db.window_tokens(built.frame_tokens[anchor], 15.0, -3.01, 0.5)
        assert len(shifted) == 150 and shifted[0] == built.frame_tokens[anchor - 60]
        ego = db.ego_poses_all()
        anchors = np.arange(0, len(built.frame_tokens), 97)
        index, valid = window_index_matrix(ego.timestamp_us, ego.timestamp_us[anchors], cfg)
        for row, a in enumerate(anchors):
            want = db.window_tokens(str(ego.token[a]), cfg.duration_s, cfg.offset_s, cfg.subsample_ratio)
            assert window_tokens(ego.token, ego.timestamp_us, int(ego.timestamp_us[a]), cfg) == want
            assert ego.token[index[row][valid[row]]].tolist() == want
            assert (
                window_indices(ego.timestamp_us, int(ego.timestamp_us[a]), cfg).tolist()
                == index[row][valid[row]].tolist()
            )


def test_sampled_ego_states_use_row_offsets(seven_scene_log) -> None:
    built, frame_in = seven_scene_log
    anchor = frame_in("scene-d", 200)
    with LogDB(built.path) as db:
        fut = db.sampled_ego_states(built.frame_tokens[anchor], [0, 2, 4], future=True)
        past = db.sampled_ego_states(built.frame_tokens[anchor], [1, 3], future=False)
        one = db.ego_state(built.frame_tokens[anchor])
    assert fut.token.tolist() == built.frame_tokens[[anchor, anchor + 2, anchor + 4]].tolist()
    assert past.token.tolist() == built.frame_tokens[[anchor - 3, anchor - 1]].tolist()  # ascending time
    assert fut.x[0] == one.x[0] == built.ego["x"][anchor]


def test_unknown_token_is_a_key_error(seven_scene_log) -> None:
    built, _ = seven_scene_log
    with LogDB(built.path) as db:
        for call in (db.ego_state, db.roadblock_ids, lambda t: db.window_tokens(t, 15.0, -3.0, 0.5)):
            with pytest.raises(KeyError):
                call("ffffffffffffffff")
        assert len(db.tracked_objects("ffffffffffffffff")) == 0


# --- all-or-nothing output -------------------------------------------------------------------
def test_writer_crash_leaves_no_file(tmp_path: Path) -> None:
    target = tmp_path / "crash.db"
    with pytest.raises(RuntimeError, match="boom"):
        with LogWriter(target) as w:
            w.write_log(token="00", vehicle_name="v", date="d", timestamp=0, logfile="f", location="l", map_version="m")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_writer_rejects_bad_rows(tmp_path: Path) -> None:
    target = tmp_path / "bad.db"
    with pytest.raises(ValueError, match="differ in length"):
        with LogWriter(target) as w:
            w.write_tracks(
                token=["00", "01"], category_token=["02"], width=[1.0, 1.0], length=[1.0, 1.0], height=[1.0, 1.0]
            )
    with pytest.raises(ValueError, match="space-free"):
        with LogWriter(target) as w:
            w.write_scenes(
                token=["00"], log_token="01", name=["s"], goal_ego_pose_token=[None], roadblock_ids=[["1 2"]]
            )
    with pytest.raises(ValueError, match="traffic light status"):
        with LogWriter(target) as w:
            w.write_traffic_lights(token=["00"], lidar_pc_token=["01"], lane_connector_id=[1], status=["blue"])
    assert list(tmp_path.iterdir()) == []


def test_same_inputs_same_bytes(log_builder) -> None:
    """Deterministic output; rewriting replaces an existing target."""
    first = log_builder(name="same", tags={3: ["stationary"]}).path.read_bytes()
    again = log_builder(name="same", tags={3: ["stationary"]}).path
    assert again.read_bytes() == first
    assert log_builder(name="same", tags={3: ["stationary"]}, seed=1).path.read_bytes() != first


def test_scenario_config_from_params() -> None:
    from cafe_ad.config import ParamsError, from_mapping
    from cafe_ad.nuplan.scenario import load_scenario_config

    cfg = load_scenario_config(Path(__file__).resolve().parents[2] / "params.yaml")
    assert cfg.step == int(1.0 / cfg.subsample_ratio) and cfg.duration_s > 0
    with pytest.raises(ParamsError, match="subsample_ratio"):
        from_mapping(ScenarioConfig, {"duration_s": 15.0, "offset_s": -3.0, "subsample_ratio": 0.0})
