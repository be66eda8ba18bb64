"""Traffic placement: exact relocation, the traffic map of a synthetic scene, scenery kept in front, options."""
from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.evaluation.placement_truth import covering
from sgv3d_data.geometry.boxes import box_corners
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.geometry.ground import cam_from_ground_from_plane
from sgv3d_data.pipeline.compose import Candidate, ComposeConfig, compose_candidates
from sgv3d_data.pipeline.placement import InstancePool, axial_difference, plan_placements
from sgv3d_data.pipeline.relocate import relocate, step_error_px, stepped_boxes, turn_homography, turned_boxes
from sgv3d_data.pipeline.traffic_map import TrafficAccumulator, TrafficMap, TrafficMapConfig
from sgv3d_data.sample import Objects
from sgv3d_data.synth import SceneRenderer, make_scene
from sgv3d_data.synth.traffic import build_paths

# pitched 12 deg, rolled 1.5 deg, fx != fy, off-centre principal point: a swapped axis cannot pass
K = np.array([[610.0, 0.0, 331.0], [0.0, 640.0, 176.0], [0.0, 0.0, 1.0]])
PLANE = [np.sin(np.deg2rad(1.5)) * -0.978, -0.978 * np.cos(np.deg2rad(1.5)), -0.2079, 6.3]
CAMERA = Camera(K, cam_from_ground_from_plane(PLANE / np.linalg.norm(PLANE[:3]) * [1, 1, 1, 1]), 640, 360)


@pytest.mark.parametrize("theta_deg", [-25.0, -7.5, 3.0, 18.0])
def test_turn_keeps_labels_exact(theta_deg):
    """Projected corners of the turned box = the homography-warped corners of the original box."""
    theta = np.deg2rad(theta_deg)
    boxes = np.array([[24.0, 3.0, 0.8, 4.4, 1.9, 1.6, 0.7], [41.0, -6.0, 1.6, 10.0, 2.5, 3.2, -1.2],
                      [15.0, 1.0, 0.85, 0.6, 0.6, 1.7, 2.5]])
    h = turn_homography(CAMERA, theta)
    for box in boxes:
        uv, _ = CAMERA.project_ground(box_corners(box[None])[0])
        warped = np.c_[uv, np.ones(8)] @ h.T
        turned_uv, _ = CAMERA.project_ground(box_corners(turned_boxes(box, theta))[0])
        np.testing.assert_allclose(warped[:, :2] / warped[:, 2:], turned_uv, atol=1e-6)
    # the turn keeps range, height and the heading relative to the ray; scale 1 is no step
    moved = turned_boxes(boxes, theta)
    np.testing.assert_allclose(np.hypot(moved[:, 0], moved[:, 1]), np.hypot(boxes[:, 0], boxes[:, 1]))
    np.testing.assert_allclose(moved[:, 2:6], boxes[:, 2:6])
    assert step_error_px(CAMERA, boxes[0], 1.0) < 1e-9
    assert step_error_px(CAMERA, boxes[0], 1.5) > 1.0  # a big range step is not exact, and says so


@pytest.mark.parametrize("max_error_px", [0.0, 0.5, 1.0, 3.0])
def test_range_step_stays_within_its_bound(max_error_px):
    """The range step toward a far spot is halved until its label-corner error is within the bound;
    a looser bound steps at least as far, and a bound of 0 leaves the instance at its range."""
    from sgv3d_data.pipeline.placement import exact_enough_scale

    box = turned_boxes(np.array([24.0, 3.0, 0.8, 4.4, 1.9, 1.6, 0.7]), 0.2)[0]
    scale = exact_enough_scale(CAMERA, box, 1.8, max_error_px)
    assert step_error_px(CAMERA, box, scale) <= max_error_px + 1e-9
    assert 1.0 <= scale <= 1.8
    if max_error_px == 0.0:
        assert scale == 1.0
    looser = exact_enough_scale(CAMERA, box, 1.8, max_error_px + 1.0)
    assert looser >= scale


def test_relocated_pixels_land_on_the_turned_label():
    """The warped mask of a rendered-like box silhouette covers the turned box's projected hull."""
    from sgv3d_data.pipeline.masks import hull_masks

    box = np.array([22.0, 2.0, 0.8, 4.4, 1.9, 1.6, 0.4])
    mask = hull_masks(CAMERA, box[None])[0]
    image = np.zeros((360, 640, 3), np.uint8)
    image[mask] = (200, 40, 40)
    ys, xs = np.nonzero(mask)
    moved = relocate(image, mask, [xs.min(), ys.min(), xs.max(), ys.max()], box, CAMERA, np.deg2rad(-12.0))
    truth = hull_masks(CAMERA, moved.box[None])[0][moved.rows, moved.cols]
    inter, union = (moved.mask & truth).sum(), (moved.mask | truth).sum()
    assert inter / union > 0.97
    assert (moved.pixels[moved.mask] == (200, 40, 40)).all()
    assert relocate(image, mask, [xs.min(), ys.min(), xs.max(), ys.max()], box, CAMERA, np.deg2rad(80.0)) is None


def test_traffic_map_covers_the_true_lanes():
    """A map built from a rendered scene's frames (no labels) puts its busy cells on lanes, along them."""
    scene = make_scene(1, domain="source", seed=3, width=320, height=180, frames=16)
    ren = SceneRenderer(scene)
    background = ren.background.image(scene.look)
    acc = TrafficAccumulator("x", scene.view.camera, TrafficMapConfig())
    for t in range(16):
        acc.add(ren.render(t).image, background, Objects(), None)
    tmap = acc.finish()
    paths = build_paths(scene.layout)
    occ = tmap.occupancy[0]
    rows, cols = np.nonzero(occ >= 0.2 * tmap.reference(0))
    xy = tmap.cell_centres(rows, cols)
    lanes = [p for p in paths if p.kind == "vehicle"]
    kinds = np.array([p.kind for p in paths])
    on_road = covering(paths, xy)[np.isin(kinds, ["vehicle", "cyclist"])].any(axis=0)
    weight = occ[rows, cols]
    assert len(xy) > 20 and (weight * on_road).sum() / weight.sum() > 0.8
    cover = covering(lanes, xy)
    heads = np.array([p.heading for p in lanes])[:, None]
    err = np.where(cover, axial_difference(tmap.heading[0][rows, cols][None], heads), np.inf).min(axis=0)
    ok = np.isfinite(err)
    assert (weight[ok] * (err[ok] <= np.deg2rad(20))).sum() / weight[ok].sum() > 0.6


def test_scenery_in_front_is_never_covered():
    """Blobs pass behind a pole (never foreground there); a pasted object over the pole keeps it visible."""
    h, w = 120, 200
    background = np.full((h, w, 3), 90, np.uint8)
    background[:, 100:104] = 200  # the pole
    acc = TrafficAccumulator("x", CAMERA_SMALL, TrafficMapConfig(min_blob_px=10, gap_fraction=0.03))
    for x0 in (70, 80, 90):
        frame = background.copy()
        car = np.zeros((h, w), bool)
        car[80:100, x0:x0 + 40] = True
        car[:, 100:104] = False  # hidden behind the pole
        frame[car] = (20, 20, 160)
        acc.add(frame, background, Objects(), None)
    tmap = acc.finish()
    assert tmap.front[85:95, 100:104].all() and not tmap.front[:, :95].any()
    box = np.array([[20.0, 0.0, 0.75, 4.0, 1.8, 1.5, 0.0]])
    mask = np.zeros((h, w), bool)
    mask[75:105, 85:120] = True
    obj = Objects(category=["car"], source_category=["car"], boxes=box, box2d=[[85.0, 75.0, 119.0, 104.0]])
    cand = Candidate(0, 0, slice(0, h), slice(0, w), mask, np.full((h, w, 3), 7, np.uint8), obj, 20.0)
    comp = compose_candidates(background, [cand], ComposeConfig(), front_range=tmap.front_range)
    front = tmap.front
    assert (comp.image[front] == background[front]).all() and (comp.instance[front] == 0).all()
    assert (comp.instance[mask & ~front] == 1).all()
    assert comp.objects.occluded[0] >= 0


CAMERA_SMALL = Camera(np.array([[150.0, 0, 100], [0, 150.0, 40], [0, 0, 1]]),
                      cam_from_ground_from_plane([0.0, -0.98, -0.199, 6.0]), 200, 120)


@pytest.mark.parametrize("field, value, message", [
    ("placement", "lanes", "placement must be traffic or source"),
    ("density", 0.0, "density must be in"),
    ("density", 11.0, "density must be in"),
    ("max_step_error_px", -0.5, "max_step_error_px must be in"),
    ("max_step_error_px", 3.5, "max_step_error_px must be in"),
])
def test_compose_config_validates(field, value, message):
    with pytest.raises(ValueError, match=message):
        ComposeConfig(**{field: value})


@pytest.mark.parametrize("kwargs, message", [
    ({"cell_m": 0.0}, "cell_m must be > 0"),
    ({"fg_levels": 0}, "fg_levels must be in"),
    ({"gap_fraction": 0.5}, "gap_fraction must be in"),
    ({"heading_smooth_m": 0.0}, "heading_smooth_m > 0"),
    ({"x_range": (5.0, 5.0)}, "empty traffic map extent"),
])
def test_traffic_map_config_validates(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TrafficMapConfig(**kwargs)


def test_cli_rejects_bad_placement_options(tmp_path):
    (tmp_path / "r").mkdir()
    (tmp_path / "b").mkdir()
    for args, text in ((["--placement", "lanes"], "'lanes' is not one of"), (["--density", "0"], "--density"),
                       (["--max-step-error", "4"], "--max-step-error")):
        res = CliRunner().invoke(ssdg, ["compose", str(tmp_path / "r"), str(tmp_path / "b"), str(tmp_path / "o"),
                                        *args])
        assert res.exit_code == 2 and text in res.output


def test_compose_without_traffic_map_is_rejected(tmp_path):
    """--placement traffic on backgrounds made with --no-traffic-map: the camera is rejected, naming the fix."""
    from sgv3d_data.pipeline.compose_step import plan_items
    from sgv3d_data.pipeline.rows import BackgroundRows, RowLocation

    from tests.shard_fixtures import write_shard_set
    from .toy_world import CAM, toy_sample

    write_shard_set(tmp_path / "bg", [toy_sample("background@cam0", CAM, [], [], kind="background")])
    backgrounds = BackgroundRows.open(tmp_path / "bg")
    loc = RowLocation("f", 0, 0, "s", "cam0", "rectified", CAM.width, CAM.height, 6.0, True, 1)
    plan = plan_items([loc], backgrounds, ComposeConfig(), {"s": (Objects(), "cam1", None)})
    assert len(plan.items) == 1 and "no traffic map" in plan.items[0].problem
    assert "--placement source" in plan.items[0].problem


def run_ssdg(*args) -> dict:
    """``ssdg ARGS --quiet --json``, asserted to succeed; its JSON summary."""
    import json

    res = CliRunner().invoke(ssdg, [str(a) for a in args] + ["--quiet", "--json"])
    assert res.exit_code == 0, (args[0], res.output)
    return json.loads(res.output)


@pytest.fixture(scope="module")
def traffic_run(tmp_path_factory):
    """synth -> import -> extract-bg -> segment -> rectify -> compose (the defaults; 6 images) on a
    small 3-scene world; the folder, with ``r`` the rectified, ``bgu`` the new camera's background
    and ``c`` the composed set."""
    t = tmp_path_factory.mktemp("traffic")
    run_ssdg("synth", t / "w", "--scenes", "3", "--frames", "12", "--size", "320x180", "--seed", "0",
             "--frame-interval", "10")
    run_ssdg("import", t / "w", t / "l", "--split", "train")
    run_ssdg("import", t / "w", t / "u", "--split", "unlabeled", "--kind", "unlabeled")
    run_ssdg("extract-bg", t / "u", t / "bgu")
    run_ssdg("extract-bg", t / "l", t / "bgl")
    run_ssdg("segment", t / "l", t / "m", "--segmenter", "bgdiff", "--backgrounds", t / "bgl")
    run_ssdg("rectify", t / "m", t / "bgu", t / "r", "--height-mode", "ray")
    assert run_ssdg("compose", t / "r", t / "bgu", t / "c", "--images-per-background", "6")["rows"] == 6
    return t


def test_traffic_composition_through_the_commands(traffic_run):
    """The defaults' composed images: labels match pixels, objects stand on the map, each range step
    within its 1 px bound, scenery in front of them uncovered."""
    from sgv3d_data.imageio import decode_instance_mask
    from sgv3d_data.pipeline.masks import grown_hull_in_window
    from sgv3d_data.pipeline.placement import MAX_STEP_ERROR_PX, MAX_TRUNCATION, MIN_OCCUPANCY
    from sgv3d_data.pipeline.traffic_map import load_traffic_map, traffic_map_path
    from sgv3d_data.geometry.projection import project_boxes
    from sgv3d_data.shards.reader import ShardSet

    t = traffic_run
    tmap = load_traffic_map(traffic_map_path(t / "bgu", "scene2"))
    objects = 0
    for row in ShardSet(t / "c"):
        assert row.provenance["placement"] == "traffic"
        inst = decode_instance_mask(row.instance_mask)
        proj = project_boxes(row.camera, row.objects.boxes)
        for k, move in enumerate(row.provenance["relocation"]):
            over = tmap.front & (inst == k + 1)  # scenery pixels it covers: only where it is nearer than the traffic
            assert (tmap.front_range[over] >= np.hypot(*row.objects.boxes[k, :2]) + 2.0).all()
            assert move[2] <= MAX_STEP_ERROR_PX + 1e-6
            assert row.objects.truncated[k] == pytest.approx(proj.truncation[k], abs=1e-5) and proj.truncation[k] <= MAX_TRUNCATION
            hull = grown_hull_in_window(proj.corners_uv[k], slice(0, row.height), slice(0, row.width), 1)
            assert not ((inst == k + 1) & ~hull).any()
            group = {"car": 0, "van": 0, "truck": 0, "bus": 0, "pedestrian": 1}.get(row.objects.category[k], 0)
            assert tmap.occupancy_at(group, row.objects.boxes[k, :2]) >= MIN_OCCUPANCY - 1e-6
        objects += len(row.objects)
    assert objects >= 6


def test_cell_centres_lie_in_the_middle_of_their_cells():
    """``cell_centres`` and ``cells`` agree: a centre maps back to its cell, and so does any point less
    than half a cell from it (the spot jitter), while one more than half a cell off leaves it."""
    config = TrafficMapConfig(cell_m=0.5)
    rows, cols = config.grid.size[1], config.grid.size[0]
    shape = (3, rows, cols)
    tmap = TrafficMap("x", config, np.zeros(shape, np.float32), np.zeros(shape, np.float32),
                      np.zeros(shape, np.float32), np.zeros(3), np.zeros((2, 2), bool), np.zeros((2, 2), np.float32))
    r, c = np.array([0, 5, rows - 1, 117]), np.array([0, 9, cols - 1, 40])
    centres = tmap.cell_centres(r, c)
    for offset in ([0.0, 0.0], [0.24, -0.24], [-0.24, 0.24]):
        back_r, back_c, inside = tmap.cells(centres + offset)
        assert inside.all() and (back_r == r).all() and (back_c == c).all()
    for offset in ([0.26, 0.0], [0.0, -0.26]):
        back_r, back_c, _ = tmap.cells(centres[[1, 3]] + offset)  # inner cells (cells() clips)
        assert ((back_r != r[[1, 3]]) | (back_c != c[[1, 3]])).all()
    assert np.allclose(tmap.cell_centres(0, 0), [config.x_range[1] - 0.25, config.y_range[1] - 0.25])


def test_later_spots_avoid_taken_road():
    """A crossing whose middle cell draws nearly every spot (its direction is the only clear one): the
    first pedestrian takes it, and the later slots spread along the crossing instead of landing on
    the same road again until the draws run out."""
    config = TrafficMapConfig(cell_m=0.5)
    shape = (3, config.grid.size[1], config.grid.size[0])
    occupancy, coherence = np.zeros(shape, np.float32), np.full(shape, 0.01, np.float32)
    crossing = TrafficMap("x", config, occupancy, np.zeros(shape, np.float32), coherence, np.array([0.0, 2.0, 0.0]),
                          np.zeros((360, 640), bool), np.zeros((360, 640), np.float32))
    r, c, _ = crossing.cells(np.array([[30.0, y] for y in np.arange(-6.0, 6.01, 0.5)]))
    occupancy[1, r, c] = 1.0
    coherence[1, r[12], c[12]] = 1.0  # weight 1 against 1e-4 for each other cell
    y = np.linspace(-5.0, 5.0, 30)
    boxes = np.stack([np.full(30, 30.0), y, np.full(30, 0.85), np.full(30, 0.6), np.full(30, 0.6),
                      np.full(30, 1.7), np.zeros(30)], axis=1)
    people = Objects(category=["pedestrian"] * 30, source_category=["Pedestrian"] * 30, boxes=boxes,
                     score=np.ones(30), box2d=np.zeros((30, 4)), truncated=np.zeros(30), occluded=np.zeros(30, int))
    pool = InstancePool.of([(people, "src", None)])
    placed, wanted = plan_placements(crossing, pool, 3.0, np.random.default_rng(0), CAMERA, 0.9)
    assert wanted >= 3 and len(placed) >= 3
    ys = np.sort([stepped_boxes(turned_boxes(pool.boxes[p.pool_index], p.theta)[0], p.scale)[0][1] for p in placed])
    assert np.diff(ys).min() >= 0.6  # side by side along the crossing, none on another's road


def test_road_users_per_frame_count_a_box_as_one_and_a_blob_as_several(tmp_path):
    """Boxes (labels, a teacher's detections) count one road user each; a map stored before blobs were
    weighted is scaled to the same count when loaded, so compose's density means the same for both."""
    import json

    from sgv3d_data.pipeline.traffic_map import (BLOB_ROAD_USERS, load_traffic_map, save_traffic_map,
                                                 traffic_map_path)

    frame = np.full((120, 200, 3), 90, np.uint8)
    boxes = np.array([[20.0, 0.0, 0.8, 4.4, 1.9, 1.6, 0.0], [30.0, 2.0, 0.8, 4.4, 1.9, 1.6, 0.1],
                      [40.0, -2.0, 0.85, 0.6, 0.6, 1.7, 1.0]])
    cars = Objects(category=["car", "car", "pedestrian"], source_category=["Car", "Car", "Pedestrian"], boxes=boxes,
                   score=np.ones(3), box2d=np.zeros((3, 4)), truncated=np.zeros(3), occluded=np.zeros(3, int))
    acc = TrafficAccumulator("x", CAMERA_SMALL, TrafficMapConfig())
    for _ in range(4):
        acc.add(frame, frame, cars, None)  # nothing moves: no blob, only the boxes
    tmap = acc.finish()
    np.testing.assert_allclose(tmap.per_frame, [2.0, 1.0, 0.0])
    assert tmap.provenance["blob_road_users"] == BLOB_ROAD_USERS
    moving = frame.copy()
    moving[80:100, 70:110] = (20, 20, 160)  # a road user and no box: one blob
    blobs = TrafficAccumulator("x", CAMERA_SMALL, TrafficMapConfig(min_blob_px=10))
    blobs.add(moving, frame, Objects(), None)
    assert blobs.blobs == 1 and blobs.finish().per_frame.sum() == pytest.approx(BLOB_ROAD_USERS)
    path = traffic_map_path(tmp_path, "x")
    save_traffic_map(path, tmap)
    assert np.array_equal(load_traffic_map(path).per_frame, tmap.per_frame)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["meta"]))
    meta["provenance"] = {**{k: v for k, v in meta["provenance"].items() if k != "blob_road_users"},
                          "boxes": 2, "blobs": 2}
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez_compressed(path, **arrays)
    np.testing.assert_allclose(load_traffic_map(path).per_frame, tmap.per_frame * (2 + 2 * BLOB_ROAD_USERS) / 4,
                               rtol=1e-6)


def test_rectified_rows_carry_each_objects_source_colour(traffic_run):
    """``instance_rgb_sums`` / ``instance_pixel_counts`` of a rectified row: per kept object, the sum
    and count of its pixels in its source frame (by the source mask's id of that object)."""
    from sgv3d_data.pipeline.rows import decoded_image, decoded_instance_mask
    from sgv3d_data.shards.reader import ShardSet

    sources = {s.sample_id: s for s in ShardSet(traffic_run / "m")}
    checked = 0
    for row in ShardSet(traffic_run / "r"):
        p = row.provenance
        src = sources[p["parents"][0]]
        image, instance = decoded_image(src), decoded_instance_mask(src)
        for k, origin in enumerate(row.objects.origin):
            mine = instance == int(origin.rsplit("#", 1)[1]) + 1
            assert p["instance_pixel_counts"][k] == int(mine.sum())
            np.testing.assert_array_equal(p["instance_rgb_sums"][k], image[mine].sum(axis=0))
            checked += 1
    assert checked >= 20


def test_placed_light_compares_the_new_camera_with_the_instances_it_places(traffic_run):
    """``--light placed`` (the default): each pasted object's gain is the new camera's road-user colour
    over the colour of the source camera's instances that compose draws into its images, and every
    pasted object is one of those draws; ``--light match`` compares with all of them."""
    from sgv3d_data.jobs import JobOptions
    from sgv3d_data.pipeline.compose_step import plan_items, placed_weights, unwhole
    from sgv3d_data.pipeline.lighting import light_gain, object_colours, pooled_colours
    from sgv3d_data.pipeline.rows import BackgroundRows, row_index
    from sgv3d_data.shards import METADATA_COLUMNS
    from sgv3d_data.shards.reader import ShardSet

    t = traffic_run
    config = ComposeConfig(images_per_background=6)
    backgrounds = BackgroundRows.open(t / "bgu")
    rect = {s.sample_id: s for s in ShardSet(t / "r").iter_samples(columns=METADATA_COLUMNS)}
    plan = plan_items(row_index(ShardSet(t / "r")), backgrounds, config,
                      {sid: (s.objects, s.provenance["source_camera"], unwhole(s)) for sid, s in rect.items()},
                      JobOptions().seed)
    weights = placed_weights(plan, config, JobOptions().seed)["scene2"]
    colours = object_colours(t / "r")
    placed, everything = pooled_colours(colours, weights), pooled_colours(colours)
    foreground = backgrounds.row("scene2").provenance["foreground_rgb"]
    where = {(s.objects.origin[k], sid): k for sid, s in rect.items() for k in range(len(s.objects))}
    pasted = 0
    for row in ShardSet(t / "c").iter_samples(columns=METADATA_COLUMNS):
        assert row.provenance["light"] == "placed"
        for k, gain in enumerate(row.provenance["light_gains"]):
            origin = row.objects.origin[k]
            (sid,) = [sid for sid in row.provenance["sources"] if (origin, sid) in where]
            assert weights[sid][where[origin, sid]] >= 1  # one of the draws
            cam = rect[sid].provenance["source_camera"]
            np.testing.assert_allclose(gain, light_gain(foreground, placed[cam]), atol=1e-4)
            pasted += 1
    assert pasted >= 6
    assert max(np.abs(placed[c] - everything[c]).max() for c in placed) > 0.5  # the draws are a selection
    run_ssdg("compose", t / "r", t / "bgu", t / "c-match", "--images-per-background", "2", "--light", "match")
    for row in ShardSet(t / "c-match").iter_samples(columns=METADATA_COLUMNS):
        for k, gain in enumerate(row.provenance["light_gains"]):
            sid = next(sid for sid in row.provenance["sources"] if (row.objects.origin[k], sid) in where)
            np.testing.assert_allclose(gain, light_gain(foreground, everything[rect[sid].provenance["source_camera"]]),
                                       atol=1e-4)


def test_the_image_border_may_cut_a_relocated_instance_up_to_the_truncation_bound():
    """A slot reaching past the image border fits while its truncation is at most ``MAX_TRUNCATION``
    (its 2D box clipped to the image); relocate cuts its pixels at the border, and compose labels it
    with the projected truncation."""
    from sgv3d_data.geometry.projection import project_boxes
    from sgv3d_data.pipeline.placement import MAX_TRUNCATION, fits

    # turn a car about the camera until its projection leaves the image on the right, a step at a time
    car = np.array([20.0, 0.0, 0.8, 4.4, 1.9, 1.6, 0.3])
    turns = np.deg2rad(np.arange(0.0, 40.0, 0.25))
    cut = [float(project_boxes(CAMERA, turned_boxes(car, -t)).truncation[0]) for t in turns]
    inside, some, most = (next(t for t, c in zip(turns, cut) if pred(c)) for pred in (
        lambda c: c == 0.0, lambda c: 0.05 < c <= MAX_TRUNCATION, lambda c: c > MAX_TRUNCATION + 0.05))
    for theta, expected in ((inside, True), (some, True), (most, False)):
        box = turned_boxes(car, -theta)[0]
        box2d = fits(CAMERA, box, [], [], 0.25)
        assert (box2d is not None) == expected
        if box2d is not None:
            np.testing.assert_allclose(box2d, project_boxes(CAMERA, box[None]).box2d[0])
            assert box2d[2] <= CAMERA.width - 1
    # relocate keeps what lands in the image: the moved mask ends at the border
    image = np.full((CAMERA.height, CAMERA.width, 3), 90, np.uint8)
    proj = project_boxes(CAMERA, car[None])
    x0, y0, x1, y1 = np.round(proj.box2d[0]).astype(int)
    mask = np.zeros(image.shape[:2], bool)
    mask[y0:y1 + 1, x0:x1 + 1] = True
    moved = relocate(image, mask, proj.box2d[0], car, CAMERA, -some)
    assert moved is not None and moved.cols.stop == CAMERA.width and moved.mask[:, -1].any()


def test_pasted_instances_cast_the_new_cameras_shadow_and_none_as_the_paper(traffic_run):
    """Each composed row records the shadow model of its camera's traffic map and darkens the ground
    in its objects' shadows by that model's factor, off the pasted pixels and the scenery in front
    of the traffic, and nothing else; the default ``--shadow none`` on the same draws gives the same
    objects with the background untouched around them."""
    from sgv3d_data.imageio import decode_instance_mask
    from sgv3d_data.pipeline.rows import decoded_image
    from sgv3d_data.pipeline.shadows import shadow_mask
    from sgv3d_data.pipeline.traffic_map import load_traffic_map, traffic_map_path
    from sgv3d_data.shards.reader import ShardSet

    t = traffic_run
    model = load_traffic_map(traffic_map_path(t / "bgu", "scene2")).shadow_model
    assert model is not None and all(0.5 < f < 0.95 for f in model.factor)
    run_ssdg("compose", t / "r", t / "bgu", t / "c-cast", "--images-per-background", "6", "--shadow", "cast")
    tmap = load_traffic_map(traffic_map_path(t / "bgu", "scene2"))
    background = decoded_image(next(iter(ShardSet(t / "bgu"))))
    for cast, plain in zip(ShardSet(t / "c-cast"), ShardSet(t / "c")):
        assert cast.provenance["shadow_model"] == pytest.approx(model.as_array().tolist(), abs=1e-4)
        assert plain.provenance["shadow_model"] is None and plain.provenance["shadow_pixels"] == 0
        assert np.allclose(cast.objects.boxes, plain.objects.boxes)
        image, other = decoded_image(cast), decoded_image(plain)
        free = decode_instance_mask(cast.instance_mask) == 0
        darkened = shadow_mask(cast.camera, cast.objects.boxes, model) & free & ~tmap.front
        assert cast.provenance["shadow_pixels"] == darkened.sum() > 0
        assert (other[free] == background[free]).all()
        expected = np.clip(np.round(background[darkened] * np.float32(model.factor)), 0, 255)
        assert (image[darkened] == expected).all()
        assert (image[free & ~darkened] == background[free & ~darkened]).all()


def test_a_traffic_maps_shadow_model_is_stored_hashed_and_absent_in_older_maps(traffic_run, tmp_path):
    """The shadow model travels with the map file and its hash; a map written before shadow models
    existed loads with none (compose then casts no shadow on it)."""
    import dataclasses

    from sgv3d_data.pipeline.traffic_map import load_traffic_map, save_traffic_map, traffic_map_path

    tmap = load_traffic_map(traffic_map_path(traffic_run / "bgu", "scene2"))
    path = traffic_map_path(tmp_path, "scene2")
    save_traffic_map(path, tmap)
    back = load_traffic_map(path)
    assert back.shadow_model == tmap.shadow_model and back.sha256 == tmap.sha256
    assert tmap.provenance["shadow"]["length_per_m"] == pytest.approx(tmap.shadow_model.length_per_m)
    assert dataclasses.replace(tmap, shadow=np.full(7, np.nan, np.float32)).sha256 != tmap.sha256
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files if k != "shadow"}
    np.savez_compressed(path, **arrays)
    assert load_traffic_map(path).shadow_model is None
