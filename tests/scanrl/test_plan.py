"""scanrl plan: any mesh, in its own units and up axis, gives a path that COLMAP reads and that
replays to the coverage it records; bad input is one line and no folder."""
import json

import numpy as np
import onnx
import pycolmap
import pytest
import trimesh
from onnx import TensorProto, helper

from scanrl.cli import main as scanrl_main
from scanrl.plan import PlanError, load_mesh, plan_mesh, write_plan
from scanrl.targets import BUNNY_PATH

FAST = {"max_views": 6}


@pytest.fixture(scope="module")
def bunny_files(tmp_path_factory):
    """The bunny as shipped (y up; its units taken as metres) and the same in centimetres, z up."""
    d = tmp_path_factory.mktemp("meshes")
    mesh = trimesh.load(BUNNY_PATH, force="mesh")
    y_up = d / "bunny_m.ply"
    mesh.export(y_up)
    z_up_cm = mesh.copy()
    v = np.asarray(z_up_cm.vertices) * 100.0
    z_up_cm.vertices = np.column_stack([v[:, 0], -v[:, 2], v[:, 1]])   # y up -> z up
    cm = d / "bunny_cm.ply"
    z_up_cm.export(cm)
    return y_up, cm


def test_the_same_mesh_in_other_units_and_up_axes_gives_the_same_path_scaled(bunny_files, tmp_path):
    y_up, cm = bunny_files
    a = plan_mesh(y_up, baseline="circ27", units="m", up="y", **FAST)
    b = plan_mesh(cm, baseline="circ27", units="cm", up="z", **FAST)
    assert a.coverage == pytest.approx(b.coverage, abs=1e-9) and len(a.poses) == 6
    to_z_up = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    for pa, pb in zip(a.poses, b.poses, strict=True):
        assert np.allclose(to_z_up @ pa[:3, 3] * 100.0, pb[:3, 3], atol=1e-6)
    assert b.frame.as_dict()["scene_units_per_mesh_unit"] == pytest.approx(a.frame.scale / 100.0)


def test_a_house_obj_in_metres_and_in_centimetres_gives_the_same_path_scaled(small_dataset, tmp_path):
    from houses3k.model.ids import house_dir

    root, _ = small_dataset
    obj = house_dir(root, "BAT6_SETA_HOUSE44") / "BAT6_SETA_HOUSE44.obj"
    cm = trimesh.load(obj, force="mesh")
    cm.apply_scale(100.0)
    cm.export(tmp_path / "house_cm.obj")
    a = plan_mesh(obj, baseline="infogain", units="m", **FAST)
    b = plan_mesh(tmp_path / "house_cm.obj", baseline="infogain", units="cm", **FAST)
    assert a.coverage == pytest.approx(b.coverage, abs=1e-6)
    for pa, pb in zip(a.poses, b.poses, strict=True):
        assert np.allclose(pa[:3, 3] * 100.0, pb[:3, 3], atol=1e-4)
        assert np.allclose(pa[:3, :3], pb[:3, :3], atol=1e-9)


def test_the_files_load_in_colmap_see_the_mesh_and_replay_to_the_recorded_coverage(bunny_files, tmp_path):
    y_up, _ = bunny_files
    plan = plan_mesh(y_up, policy="shipped", units="m", up="y", **FAST)   # the shipped generalist
    out = write_plan(plan, tmp_path / "plan")
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["path.json", "cameras.txt", "images.txt", "points3D.txt", "waypoints.csv", "waypoints_enu.csv",
         "coverage.png", "path.png", "reconstruction.ply"])
    doc = json.loads((out / "path.json").read_text())
    assert doc["planner"] == "scanrl_geometry.onnx" and len(doc["planner_sha256"]) == 64
    assert [v["coverage"] for v in doc["views"]] == plan.coverage and doc["frame"]["up"] == "y"
    rec = pycolmap.Reconstruction()
    rec.read_text(str(out))
    assert rec.num_images() == len(plan.poses) and rec.num_points3D() == len(plan.reconstruction) > 0
    mesh_pts = trimesh.load(y_up, force="mesh").sample(2000, seed=0)
    cam = next(iter(rec.cameras.values()))
    for image in rec.images.values():
        pose = image.cam_from_world() if callable(image.cam_from_world) else image.cam_from_world
        x = (pose.rotation.matrix() @ mesh_pts.T).T + pose.translation
        front = x[:, 2] > 0
        uv = x[front, :2] / x[front, 2:] * [cam.params[0], cam.params[1]] + [cam.params[2], cam.params[3]]
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
        assert front.all() and inside.mean() > 0.9, image.name   # the mesh is in front, in the picture
    view = doc["views"][2]
    assert np.allclose(view["position"], plan.poses[2][:3, 3]) and len(view["quaternion_wxyz"]) == 4

    # the recorded path, replayed pose by pose in a fresh env, gives the recorded coverage
    from scanrl.plan import _env_for, load_mesh

    loaded, v, frame = load_mesh(y_up, "m", "y")
    from scanrl.config import EnvConfig

    env, *_ = _env_for(y_up, v, np.asarray(loaded.faces), frame,
                      EnvConfig.from_card(BUNNY_PATH.parent.parent / "policies" / "scanrl_geometry.onnx"))
    env.reset(seed=0)
    got = [env.coverage]
    for pose in plan.scene_path[1:]:
        env.pose = pose
        gray, depth = env.view()
        env.score(gray, depth, 0.0)
        got.append(env.coverage)
    assert got == pytest.approx(plan.coverage, abs=1e-9)


def _continuous_policy(path):
    obs = helper.make_tensor_value_info("obs", TensorProto.UINT8, ["N", 6, 84, 84])
    act = helper.make_tensor_value_info("action", TensorProto.FLOAT, ["N", 3])
    nodes = [helper.make_node("Cast", ["obs"], ["f"], to=TensorProto.FLOAT),
             helper.make_node("ReduceMean", ["f"], ["m"], axes=[1, 2, 3], keepdims=1),
             helper.make_node("Reshape", ["m", "shape"], ["m2"]),
             helper.make_node("Concat", ["m2", "m2", "m2"], ["action"], axis=1)]
    shape = helper.make_tensor("shape", TensorProto.INT64, [2], [-1, 1])
    graph = helper.make_graph(nodes, "p", [obs], [act], initializer=[shape])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 9
    onnx.save(model, str(path))
    return path


def test_bad_input_is_one_line_and_no_folder(tmp_path, capsys):
    (tmp_path / "empty.obj").write_text("")
    (tmp_path / "junk.stl").write_bytes(b"\x00\x01 not a mesh at all")
    trimesh.PointCloud(np.random.default_rng(0).random((100, 3))).export(tmp_path / "cloud.ply")
    trimesh.creation.box((10, 10, 0.01)).export(tmp_path / "sheet.obj")
    trimesh.creation.box((3, 3, 3)).export(tmp_path / "box.obj")
    trimesh.creation.box((3000, 2000, 300)).export(tmp_path / "city.obj")
    cases = [
        (["missing.obj"], "missing.obj: no such file"),
        (["empty.obj"], "empty.obj: "),
        (["junk.stl"], "junk.stl: "),
        (["cloud.ply"], "cloud.ply: a point cloud"),
        (["sheet.obj"], "sheet.obj: too thin to scan around"),
        (["box.obj", "--units", "mm"], "box.obj: 0.00735 m across at --units mm"),
        (["city.obj"], "city.obj: 3.66e+03 m across at --units m"),
        (["box.obj", "--units", "in", "--max-views", "0"], "--max-views must be >= 1"),
        (["box.obj", "--policy", str(_continuous_policy(tmp_path / "cont.onnx")), "--default-env"],
         "cont.onnx: continuous policy"),
        (["box.obj", "--policy", str(tmp_path / "cont.onnx")], "cont.onnx: no card beside it (cont.json"),
    ]
    for args, message in cases:
        out = tmp_path / "out"
        assert scanrl_main(["plan", *[a if a.startswith("-") or "/" in a or a.isdigit() or a in
                                      ("mm", "in") else str(tmp_path / a) for a in args], "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, (args, err)
        assert not out.exists() and not list(tmp_path.glob(".out.*"))
    with pytest.raises(PlanError, match="too thin"):
        load_mesh(tmp_path / "sheet.obj")
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "x").write_text("mine")
    assert scanrl_main(["plan", str(tmp_path / "box.obj"), "--baseline", "circ27", "--max-views", "2",
                        "--out", str(tmp_path / "taken")]) == 2
    assert "taken: exists and is not empty" in capsys.readouterr().err


def test_an_open_mesh_is_planned_with_a_warning(tmp_path, capsys):
    box = trimesh.creation.box((4, 3, 2.5))
    box.update_faces(np.arange(len(box.faces)) != 0)   # one triangle missing: not watertight
    box.export(tmp_path / "open.obj")
    assert scanrl_main(["plan", str(tmp_path / "open.obj"), "--baseline", "circ27", "--max-views", "3",
                        "--out", str(tmp_path / "p")]) == 3   # written, and the goal missed at 3 views
    captured = capsys.readouterr()
    assert "open.obj is not watertight; it was planned all the same" in captured.err
    assert "3 views (circ27)" in captured.out and (tmp_path / "p" / "path.json").exists()
    assert "the goal was missed" in captured.err and "after 3 views, goal 96%" in captured.err


def test_coverage_is_a_share_of_the_reachable_surface_and_the_ceiling_replays_to_it(tmp_path):
    # a block with a pit no pose sees into: its floor is out of every planner's reach, and the
    # goal is a share of what is within it
    box = trimesh.creation.box((10, 10, 10))
    box.apply_translation((0, 0, 5))
    pit = trimesh.creation.box((0.3, 0.3, 9.0))
    pit.apply_translation((0, 0, 5.51))
    path = tmp_path / "pit.ply"
    trimesh.boolean.difference([box, pit], engine="manifold").export(path)
    plan = plan_mesh(path, baseline="ceiling", coverage=0.99, max_views=30)
    assert plan.reachable_share < 0.995 and plan.solved and plan.coverage[-1] > 0.99
    assert plan.final_coverage_all < plan.coverage[-1]
    assert plan.planner.startswith("ceiling (exact")
    doc = json.loads((write_plan(plan, tmp_path / "out") / "path.json").read_text())
    assert doc["reachable_share"] == plan.reachable_share and doc["final_coverage_all_surface"] < doc["final_coverage"]


def test_by_default_the_views_are_chosen_for_the_mesh_fewer_than_the_ceilings(bunny_files, tmp_path, capsys):
    y_up, _ = bunny_files
    chosen = plan_mesh(y_up, units="m", up="y", overlap=1)
    ceiling = plan_mesh(y_up, baseline="ceiling", units="m", up="y")
    assert chosen.planner.startswith("views") and chosen.solved and len(chosen.poses) < ceiling.planner_views
    # planned for structure from motion too: 90% of the surface in 3 views on 3 rays, no zoom-ins; the
    # ceiling's fewest steps are too thin for it, and views were added after them
    sfm = plan_mesh(y_up, units="m", up="y")
    assert sfm.solved and sfm.overlap == 3 and sfm.overlap_share >= 0.9 and sfm.planner_views is None
    assert ceiling.planner_views < len(ceiling.poses) and ceiling.overlap_share >= 0.9
    assert len(chosen.poses) < len(sfm.poses) <= 50
    rays = {(round(p.azimuth_deg, 6), round(p.elevation_deg, 6)) for p in sfm.scene_path}
    assert len(rays) == len(sfm.scene_path)
    # every view but the start (the env's) aims at the middle of the mesh's height, not the ground
    aims = {round(p.aim_height, 9) for p in sfm.scene_path[1:]}
    assert sfm.scene_path[0].aim_height == 0.0 and len(aims) == 1 and aims.pop() > 0
    # the same views, flown in another order, cover the same (fusion does not care for order)
    from scanrl.plan import _env_for

    loaded, v, frame = load_mesh(y_up, "m", "y")
    from scanrl.config import EnvConfig

    env, *_ = _env_for(y_up, v, np.asarray(loaded.faces), frame, EnvConfig(terminal_coverage=0.96))
    env.reset(seed=0)
    assert {round(p.aim_height, 9) for p in chosen.scene_path[1:]} == {round(env.target.middle_height, 9)}
    for pose in reversed(chosen.scene_path[1:]):
        env.pose = pose
        env.score(*env.view(), 0.0)
    assert env.coverage == pytest.approx(chosen.coverage[-1], abs=2e-3)
    # `--policy` alone is the shipped generalist, as the default was before
    assert scanrl_main(["plan", str(y_up), "--up", "y", "--policy", "--max-views", "3", "--out",
                        str(tmp_path / "gen")]) == 3
    assert "(scanrl_geometry.onnx)" in capsys.readouterr().out


def test_the_flight_visits_every_view_once_from_the_start_by_a_short_tour():
    from scanrl.view_selection import _tour

    rng = np.random.default_rng(0)
    line = np.zeros((8, 3))
    line[:, 0] = [0, 5, 2, 7, 1, 6, 3, 4]
    assert [int(line[i, 0]) for i in _tour(list(line))] == list(range(8))   # along the line, in order
    pts = rng.normal(size=(12, 3))
    order = _tour(list(pts))
    assert order[0] == 0 and sorted(order) == list(range(12))
    length = sum(np.linalg.norm(pts[a] - pts[b]) for a, b in zip(order[:-1], order[1:], strict=True))
    as_given = sum(np.linalg.norm(pts[a] - pts[a + 1]) for a in range(11))
    assert length < as_given


def test_the_flight_is_written_in_east_north_up_with_compass_headings_and_on_the_map(bunny_files, tmp_path):
    import csv

    from scanrl.flight import LITCHI_COLUMNS, Origin, heading_pitch

    assert heading_pitch([0, 1, 0]) == pytest.approx((0.0, 0.0))              # looking north, level
    assert heading_pitch([-1, 0, -1]) == pytest.approx((270.0, -45.0))        # west, 45 degrees down
    assert heading_pitch([1, -1, 0])[0] == pytest.approx(135.0)               # south-east
    o = Origin.parse("0, 10, 50")
    lat, lon, alt = o.geodetic([[0.0, 1000.0, 5.0]])[0]
    assert lat == pytest.approx(1000 / 6335439 * 180 / np.pi, rel=1e-6) and lon == 10 and alt == 55
    for bad in ("1,2", "a,b,c", "95,0,0"):
        with pytest.raises(ValueError, match="--origin"):
            Origin.parse(bad)

    y_up, _ = bunny_files
    out = tmp_path / "p"
    assert scanrl_main(["plan", str(y_up), "--up", "y", "--baseline", "circ27", "--max-views", "4",
                        "--origin", "47.37,8.54,408", "--out", str(out)]) in (0, 3)
    rows = list(csv.DictReader(open(out / "waypoints_enu.csv")))
    assert len(rows) == 4 and float(rows[0]["latitude"]) == pytest.approx(47.37, abs=1e-3)
    for r in rows:   # every view looks at the footprint's centre on the ground: its heading points there
        e, n, u = (float(r[k]) for k in ("east_m", "north_m", "up_m"))
        assert float(r["heading_deg"]) == pytest.approx(np.degrees(np.arctan2(-e, -n)) % 360, abs=1e-2)
        assert float(r["gimbal_pitch_deg"]) == pytest.approx(-np.degrees(np.arctan2(u, np.hypot(e, n))), abs=1e-2)
    litchi = list(csv.reader(open(out / "litchi.csv")))
    assert litchi[0] == LITCHI_COLUMNS and len(litchi) == 5 and all(len(r) == len(LITCHI_COLUMNS) for r in litchi)
    assert scanrl_main(["plan", str(y_up), "--origin", "1,2", "--out", str(tmp_path / "q")]) == 2


def test_the_drone_camera_is_fused_with_and_named_in_colmaps_files(bunny_files, tmp_path):
    from scanrl.plan import parse_camera

    y_up, _ = bunny_files
    # a 70-degree camera (17.3 mm sensor, 12.3 mm lens, 5280 x 3956 pixels)
    out = tmp_path / "p"
    assert scanrl_main(["plan", str(y_up), "--up", "y", "--sensor", "17.3,12.3,5280,3956", "--overlap", "1",
                        "--out", str(out)]) == 0
    line = (out / "cameras.txt").read_text().splitlines()[1].split()
    assert line[:4] == ["1", "PINHOLE", "5280", "3956"] and float(line[4]) == pytest.approx(12.3 / 17.3 * 5280)
    doc = json.loads((out / "path.json").read_text())
    assert doc["intrinsics"]["width"] == 5280 and doc["solved"]
    wide = plan_mesh(y_up, units="m", up="y", overlap=1)
    narrow = plan_mesh(y_up, units="m", up="y", overlap=1, camera=parse_camera(sensor="17.3,12.3,5280,3956"))
    assert len(narrow.poses) >= len(wide.poses)       # a narrower view covers less a view
    for bad, msg in (("1,2,3", "wants 6 positive"), ("100,100,10,10,50,50", "field of view is wider"),
                     ("640,480,500,500,700,240", "principal point")):
        with pytest.raises(ValueError, match=msg):
            parse_camera(bad)
    # a policy still sees the observation it was trained on
    from scanrl.env import ScanEnv

    env = ScanEnv(house="BAT1_SETA_HOUSE3", target_store=None)
    obs, _ = env.reset(seed=0)
    env.use_camera(narrow.camera.resized(160, 120))
    assert env.image_camera != env.depth_camera
    again, _ = env.reset(seed=0)
    assert np.array_equal(obs, again)


def test_densify_keeps_the_views_and_spaces_the_ones_between():
    from scanrl.poses import Pose
    from scanrl.view_selection import densify

    views = [Pose(0.0, 45.0, 150.0), Pose(180.0, 10.0, 100.0), Pose(190.0, 80.0, 100.0), Pose(10.0, 80.0, 120.0)]
    dense = densify(views, 20.0)
    assert [p for p in dense if p in views] == views and dense[0] == views[0] and dense[-1] == views[-1]
    units = [p.position() / p.distance for p in dense]
    gaps = [np.degrees(np.arccos(np.clip(a @ b, -1, 1))) for a, b in zip(units[:-1], units[1:], strict=True)]
    assert max(gaps) <= 20.0 + 1e-6 and len(dense) > len(views)
    assert densify(views, 0) == views
    opposite = densify([Pose(0.0, 0.0, 100.0), Pose(180.0, 0.0, 100.0)], 45.0)
    assert len(opposite) == 5 and all(np.isfinite(p.as_array()).all() for p in opposite)


@pytest.mark.slow
def test_verify_reconstructs_the_planned_views_of_a_textured_house(small_dataset, tmp_path, capsys):
    from houses3k.model.ids import house_dir

    root, _ = small_dataset
    obj = house_dir(root, "BAT1_SETA_HOUSE44") / "BAT1_SETA_HOUSE44.obj"
    out = tmp_path / "p"
    scanrl_main(["plan", str(obj), "--max-angle", "15", "--max-views", "80", "--verify", "--out", str(out)])
    res = json.loads((out / "verify.json").read_text())
    assert res["texture"] == "the mesh's" and res["render_width"] == 640 and res["views"] > 20
    # views 15 degrees apart register in chains; the camera error is after aligning what registered
    assert res["registered_views"] >= 5 and res["camera_error"] < 0.05
    assert 0 < res["sfm_coverage"] <= 1 and (out / "verify.png").stat().st_size > 10_000
    assert "views registered by SfM" in capsys.readouterr().out


def test_a_textured_house_obj_is_watertight_once_its_seams_are_welded(small_dataset):
    from houses3k.model.ids import house_dir
    from scanrl.plan import _watertight

    root, _ = small_dataset
    loaded, _, _ = load_mesh(house_dir(root, "BAT1_SETA_HOUSE44") / "BAT1_SETA_HOUSE44.obj")
    assert not loaded.is_watertight and _watertight(loaded)   # trimesh keeps the UV seams apart
    box = trimesh.creation.box((4, 3, 2.5))
    box.update_faces(np.arange(len(box.faces)) != 0)
    assert not _watertight(box)


def test_a_point_counts_as_seen_in_overlap_only_with_two_rays_apart():
    from scanrl.view_selection import MIN_TRIANGULATION_DEG, k_seen, overlap_share

    points = np.array([[0.0, 0.0, 0.0], [50.0, 0.0, 0.0]])
    # three cameras nearly on one line through the first point (a zoom and a step aside), and a
    # fourth well apart
    cams = np.array([[0.0, -100.0, 0.0], [0.0, -150.0, 0.0], [1.0, -200.0, 0.0], [100.0, -100.0, 0.0]])
    all_see = np.ones((4, 2), dtype=bool)
    assert not k_seen(all_see[:3], 3, cams[:3], points)[0]   # 0.3 degrees apart at most
    assert k_seen(all_see, 3, cams, points).all()          # the fourth is 45 degrees off
    assert k_seen(all_see[:3], 3, cams[:3], points, min_angle_deg=0.0)[0]
    assert not k_seen(all_see[:2], 3, cams[:2], points).any()    # two views are not three
    assert overlap_share(all_see[:3], 3, cams[:3], points) == 0.5   # the second point sees them apart
    assert 0 < MIN_TRIANGULATION_DEG < 45


def test_a_policys_or_a_baselines_path_is_topped_up_for_overlap_without_its_repeats(bunny_files, tmp_path):
    """A planner that is not the default one flies its path, its repeated views left out, then the
    views top_up adds until the overlap goal; the plan says which views were the planner's."""
    from scanrl.view_selection import top_up

    y_up, _ = bunny_files
    alone = plan_mesh(y_up, baseline="circ27", units="m", up="y", overlap=1)
    topped = plan_mesh(y_up, baseline="circ27", units="m", up="y", overlap=3, overlap_goal=0.95)
    own = topped.planner_views
    assert alone.planner_views is None and own == len(alone.poses) < len(topped.poses) <= 50
    assert topped.planner == "circ27"
    np.testing.assert_allclose(topped.coverage[:own], alone.coverage, atol=1e-12)
    assert topped.planner_coverage == alone.coverage[-1] and topped.overlap_share >= 0.95
    for a, b in zip(topped.poses[:own], alone.poses, strict=True):
        np.testing.assert_allclose(a, b)
    doc = json.loads((write_plan(topped, tmp_path / "t") / "path.json").read_text())
    assert doc["planner_views"] == own and doc["planner_coverage"] == alone.coverage[-1]
    # a path that meets the goal already gets nothing, and a looping one loses its repeats
    from scanrl.config import EnvConfig
    from scanrl.plan import _env_for

    loaded, v, frame = load_mesh(y_up, "m", "y")
    env, *_ = _env_for(y_up, v, np.asarray(loaded.faces), frame, EnvConfig())
    assert top_up(env, topped.scene_path, 0.96, 3, 0.95, 50) == []
    assert top_up(env, alone.scene_path, 0.96, 1, 0.95, 50) == []
    env.reset(seed=0)
    loop = [env.pose]
    for a in (0, 1, 0, 1, 0, 1):   # back and forth between two poses
        env.step(a)
        loop.append(env.pose)
    added = top_up(env, loop, 0.96, 3, 0.9, 6)
    assert len(added) == 6 - len(set(loop)) and not set(added) & set(loop)
