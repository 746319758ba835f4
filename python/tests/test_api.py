"""The skysweep Python bindings on a small synthetic flight: round trips, numpy layouts, errors."""

import filecmp
import json
import os
import pickle
import subprocess
import threading

import numpy as np
import pytest

import skysweep
from conftest import FLIGHT_ARGS, skysweep_binary, skysweep_run, synth_flight

W, H = 160, 96
RENDER = dict(frames=5, width=W, height=H, render={"shadows": False, "supersampling": 1})


@pytest.fixture(scope="module")
def frames():
    return skysweep.synth.render_flight(seed=5, **RENDER)


@pytest.fixture(scope="module")
def depth_options(frames):
    gt = frames[2]["depth"]
    valid = gt[gt > 0]
    return skysweep.DepthOptions(min_depth=float(valid.min()) * 0.9,
                                 max_depth=float(valid.max()) * 1.1, num_threads=2)


def test_read_model_cameras(flight):
    model = skysweep.read_model(str(flight / "sparse"))
    names = model.image_names()
    assert names == sorted(names) and len(names) == 7
    assert len(model.images) == 7 and len(model.cameras) == 7
    cam = model.camera(names[3])
    assert cam.K.shape == (3, 3) and cam.R.shape == (3, 3) and cam.C.shape == (3,)
    assert np.allclose(cam.R.T @ cam.R, np.eye(3), atol=1e-9)
    assert (cam.width, cam.height) == (W, H)
    # A point on the optical axis projects to the principal point; one behind is None.
    p = cam.project(cam.C + 50.0 * cam.R[:, 2])
    assert np.allclose(p, cam.K[:2, 2], atol=1e-9)
    assert cam.project(cam.C - 50.0 * cam.R[:, 2]) is None
    many = cam.project(np.stack([cam.C + 50.0 * cam.R[:, 2], cam.C - 50.0 * cam.R[:, 2]]))
    assert np.allclose(many[0], cam.K[:2, 2]) and np.isnan(many[1]).all()
    # The same camera by id; points seen by it lie in front of it.
    img_id = [i for i, im in model.images.items() if im.name == names[3]][0]
    assert np.allclose(model.camera(img_id).P, cam.P)
    pts = model.points_seen_by(names[3])
    assert pts.shape[1] == 3 and len(pts) >= 8
    assert ((pts - cam.C) @ cam.R[:, 2] > 0).all()
    with pytest.raises(KeyError):
        model.camera("nope.png")


def test_camera_scaled_pickle_and_errors():
    cam = skysweep.Camera.from_intrinsics(100, 110, 80, 48, 160, 96)
    s = cam.scaled(0.5)
    assert np.allclose(s.K[:2], cam.K[:2] * 0.5) and (s.width, s.height) == (80, 48)
    back = pickle.loads(pickle.dumps(cam))
    assert np.array_equal(back.P, cam.P)
    X = cam.back_project([10.5, 20.5], 30.0)
    assert np.allclose(cam.project(X), [10.5, 20.5])
    bad_r = np.diag([1.0, 1.0, -1.0])  # det -1: not a rotation
    with pytest.raises(ValueError):
        skysweep.Camera(cam.K, bad_r, np.zeros(3), 160, 96)


def test_sparse_model_round_trip(tmp_path):
    m = skysweep.SparseModel()
    R = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])  # looking down
    for i in range(3):
        cam = skysweep.Camera.from_intrinsics(120, 120, 80, 48, 160, 96, R, [i * 2.0, 0, 50])
        m.add_image(f"{i:06d}.png", cam)
    m.write_text(str(tmp_path / "text"))
    m.write_binary(str(tmp_path / "bin"))
    for d in ("text", "bin"):
        r = skysweep.read_model(str(tmp_path / d))
        assert r.image_names() == ["000000.png", "000001.png", "000002.png"]
        for name in r.image_names():
            assert np.allclose(r.camera(name).P, m.camera(name).P, atol=1e-9)


def test_read_model_errors(tmp_path):
    with pytest.raises(OSError, match="no such"):
        skysweep.read_model(str(tmp_path / "missing"))
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "cameras.txt").write_text("1 PINHOLE 100 not-a-number\n")
    (tmp_path / "bad" / "images.txt").write_text("")
    with pytest.raises(OSError, match="cameras.txt"):
        skysweep.read_model(str(tmp_path / "bad"))


def test_depth_options_fields_json_validate():
    o = skysweep.DepthOptions(scale=0.25, p1=7, p2=70, roi_margin=8, refine=False,
                              plane_sets=[skysweep.PlaneSet([0, 0.3, -1], 64),
                                          skysweep.PlaneSet(num_planes=64)])
    j = json.loads(o.to_json())
    fields = ["scale", "min_depth", "max_depth", "plane_sets", "census_prefilter_sigma", "p1",
              "p2", "lsd_adaptive_p2", "lsd_min_length", "lsd_line_width", "roi_margin",
              "refine", "median", "min_confidence", "num_threads", "use_simd", "per_roi_planes",
              "roi_fine_step",
              "bilinear_sampling", "matching_upsampling", "coarse_to_fine", "band_planes",
              "max_band_planes", "ambiguous_band_planes", "coarse_min_size"]
    assert set(j) == set(fields)
    for f in fields:
        assert hasattr(o, f)
    back = skysweep.DepthOptions.from_json(o.to_json())
    assert back == o and back.total_planes() == 128 and back.plane_sets[0].num_planes == 64
    assert pickle.loads(pickle.dumps(o)) == o
    assert "min_depth" in o.validate()  # the depth range is required
    o.min_depth, o.max_depth = 10.0, 100.0
    assert o.validate() == ""
    o.scale = 2.0
    assert o.validate() == "scale = 2 must be in (0, 1]"
    with pytest.raises(ValueError, match="scale") as e:
        skysweep.DepthEngine(o)
    assert e.value.field == "scale" and e.value.detail == "= 2 must be in (0, 1]"
    assert str(e.value) == "scale = 2 must be in (0, 1]"
    with pytest.raises(ValueError, match="unknown field"):
        skysweep.DepthOptions(scael=0.5)
    with pytest.raises(ValueError, match="bogus") as e:
        skysweep.DepthOptions.from_json('{"bogus": 1}')
    assert e.value.field == ""  # an error that names no option field


def test_depth_engine_accuracy_and_outputs(frames, depth_options):
    engine = skysweep.DepthEngine(depth_options)
    res = engine.run([f["image"] for f in frames], [f["camera"] for f in frames])
    assert res.depth.shape == (H // 2, W // 2) and res.depth.dtype == np.float32
    assert res.confidence.shape == res.depth.shape and res.plane_index.shape == res.depth.shape
    assert res.camera.width == W // 2
    assert {"cost", "sgm", "wta"} <= set(res.timings)
    # Zero-copy: the arrays own no data of their own (a capsule holds the library's image).
    assert not res.depth.flags.owndata and res.depth.base is not None
    # Accuracy against the ground truth at the processing scale (nearest sample).
    gt = frames[2]["depth"][1::2, 1::2]
    valid = (res.depth > 0) & (gt > 0)
    assert valid.mean() > 0.5
    rel = np.abs(res.depth[valid] - gt[valid]) / gt[valid]
    # At 80x48 pixels the engine reaches a median of ~7 % (a random depth map: ~24 %).
    assert np.median(rel) < 0.12 and (rel < 0.1).mean() > 0.5, np.median(rel)


def test_numpy_layouts_give_identical_depth(frames, depth_options):
    engine = skysweep.DepthEngine(depth_options)
    cams = [f["camera"] for f in frames]
    rgb = [f["image"] for f in frames]
    ref = engine.run(rgb, cams)
    padded = []  # rows with padding: used in place (row stride > width * channels)
    for im in rgb:
        big = np.zeros((H, W + 7, 3), np.uint8)
        big[:, :W] = im
        padded.append(big[:, :W])
    fortran = [np.asfortranarray(im) for im in rgb]  # copied to rows first
    flipped = [np.ascontiguousarray(im[::-1])[::-1] for im in rgb]  # negative row stride
    for variant in (padded, fortran, flipped):
        r = engine.run(variant, cams)
        assert np.array_equal(r.depth, ref.depth) and np.array_equal(r.confidence, ref.confidence)
    gray = [np.ascontiguousarray(im.mean(axis=2).astype(np.uint8)) for im in rgb]
    g1 = engine.run(gray, cams)
    g2 = engine.run([g[:, :, None] for g in gray], cams)
    assert np.array_equal(g1.depth, g2.depth) and (g1.depth > 0).mean() > 0.5


def test_selective_rois(frames, depth_options):
    engine = skysweep.DepthEngine(depth_options)
    box = (40.0, 20.0, 100.0, 70.0)
    res = engine.run([f["image"] for f in frames], [f["camera"] for f in frames], rois=[box])
    inside = np.zeros(res.depth.shape, bool)
    inside[10:35, 20:50] = True  # the box at scale 0.5
    assert (res.plane_index[~inside] == -1).all() and (res.depth[~inside] == 0).all()
    assert (res.plane_index[inside] >= 0).all()
    assert 0 < res.roi_area_share < 0.3


def test_depth_engine_errors(frames, depth_options):
    engine = skysweep.DepthEngine(depth_options)
    imgs = [f["image"] for f in frames]
    cams = [f["camera"] for f in frames]
    with pytest.raises(ValueError, match="five images"):
        engine.run(imgs[:4], cams[:4])
    with pytest.raises(ValueError, match="uint8"):
        engine.run([im.astype(np.float32) for im in imgs], cams)
    with pytest.raises(ValueError, match="HxW"):
        engine.run([im[:, :, :2] for im in imgs], cams)
    with pytest.raises(ValueError):  # image size differs from its camera's
        engine.run([im[:, :-2] for im in imgs], cams)
    with pytest.raises(ValueError):  # box outside the image
        engine.run(imgs, cams, rois=[(0, 0, 1000, 1000)])


def test_gil_released_during_run(frames, depth_options):
    engine = skysweep.DepthEngine(depth_options)
    imgs = [f["image"] for f in frames]
    cams = [f["camera"] for f in frames]
    ticks = 0
    t = threading.Thread(target=lambda: [engine.run(imgs, cams) for _ in range(3)])
    t.start()
    while t.is_alive():
        ticks += 1
    t.join()
    assert ticks > 1000  # the main thread ran Python while the engine computed


def test_num_threads_setting_keeps_results(frames, depth_options):
    before = skysweep.get_num_threads()
    try:
        skysweep.set_num_threads(1)
        assert skysweep.get_num_threads() == 1
        o = skysweep.DepthOptions.from_json(depth_options.to_json())
        o.num_threads = 0
        one = skysweep.DepthEngine(o).run([f["image"] for f in frames], [f["camera"] for f in frames])
    finally:
        skysweep.set_num_threads(0)
    assert skysweep.get_num_threads() == before or before != skysweep.get_num_threads() == os.cpu_count()
    two = skysweep.DepthEngine(depth_options).run([f["image"] for f in frames],
                                                   [f["camera"] for f in frames])
    assert np.array_equal(one.depth, two.depth)


def test_synth_arrays_and_write_flight_matches_cli(tmp_path, frames):
    f = frames[0]
    assert f["image"].shape == (H, W, 3) and f["image"].dtype == np.uint8
    assert f["depth"].shape == (H, W) and f["depth"].dtype == np.float32
    assert f["instance_mask"].dtype == np.uint16 and f["boxes"]
    assert set(skysweep.synth.flight_options()) >= {"frames", "width", "town", "render"}
    with pytest.raises(ValueError):
        skysweep.synth.render_flight(seed=1, frames=5, width=8)  # width below 16
    py_dir = tmp_path / "py"
    skysweep.synth.write_flight(str(py_dir), seed=9, frames=7, width=W, height=H,
                                render={"shadows": False, "supersampling": 1})
    cli_dir = synth_flight(tmp_path / "cli", seed=9)
    for sub in ("images", "sparse"):
        cmp = filecmp.dircmp(py_dir / sub, cli_dir / sub)
        assert not cmp.diff_files and not cmp.left_only and not cmp.right_only
        for name in cmp.same_files:
            assert (py_dir / sub / name).read_bytes() == (cli_dir / sub / name).read_bytes()
    assert "--frames" in FLIGHT_ARGS


def test_run_sequence_matches_cli(flight, tmp_path):
    s = skysweep.run_sequence(flight / "sparse", flight / "images", tmp_path / "py", full=True,
                              num_threads=2, depth={"scale": 0.5})
    assert [k["name"] for k in s["key_frames"]] == ["000002.png", "000003.png", "000004.png"]
    assert s["frames_seen"] == 7 and not s["interrupted"]
    cli = skysweep_run(flight, tmp_path / "cli", "--full")
    for k in ("000002", "000003", "000004"):
        for f in os.listdir(cli / k):
            assert (tmp_path / "py" / k / f).read_bytes() == (cli / k / f).read_bytes(), f
    assert (tmp_path / "py" / "report.html").exists()


def test_run_sequence_errors(flight, tmp_path):
    with pytest.raises(ValueError, match="key_every") as e:
        skysweep.run_sequence(flight / "sparse", flight / "images", tmp_path, full=True,
                              key_every=0)
    assert e.value.field == "key_every" and e.value.detail == "= 0 must be >= 1"
    with pytest.raises(ValueError) as e:
        skysweep.run_sequence(flight / "sparse", flight / "images", tmp_path, full=True,
                              depth={"scale": 2.0})
    assert e.value.field == "depth.scale"
    with pytest.raises(OSError, match="no such"):
        skysweep.run_sequence(flight / "sparse", tmp_path / "nothing", tmp_path, full=True)
    with pytest.raises(ValueError, match="unknown field"):
        skysweep.run_sequence(flight / "sparse", flight / "images", tmp_path, fulll=True)


def test_run_options_mask_filter_pickles():
    o = skysweep.RunOptions(mask_filter=False, compare_full=True)
    back = pickle.loads(pickle.dumps(o))
    assert back.mask_filter is False and back.compare_full is True
    assert skysweep.RunOptions().mask_filter is True


def test_run_options_city_model_pickles():
    o = skysweep.RunOptions(city_model="city.gml", city_transform="transform.json",
                            change_options='{"min_lod_m": 1.5}')
    back = pickle.loads(pickle.dumps(o))
    assert back.city_model == "city.gml" and back.city_transform == "transform.json"
    assert json.loads(back.change_options)["min_lod_m"] == 1.5
    with pytest.raises(ValueError, match="unknown change option"):
        skysweep.RunOptions(change_options='{"min_lod": 1}')


def test_run_sequence_resumes(flight, tmp_path):
    s = skysweep.run_sequence(flight / "sparse", flight / "images", tmp_path, full=True)
    assert s["resumed_key_frames"] == 0
    depth = (tmp_path / "000003" / "depth.pfm").read_bytes()
    r = skysweep.run_sequence(flight / "sparse", flight / "images", tmp_path, full=True, resume=True)
    assert r["resumed_key_frames"] == len(s["key_frames"])
    assert (tmp_path / "000003" / "depth.pfm").read_bytes() == depth
    with pytest.raises(OSError, match="key_every is 2 but was 1 in the interrupted run: cannot resume"):
        skysweep.run_sequence(flight / "sparse", flight / "images", tmp_path, full=True,
                              resume=True, key_every=2)
    o = pickle.loads(pickle.dumps(skysweep.RunOptions(resume=True, follow_max_backlog=8)))
    assert o.resume and o.follow_max_backlog == 8


def test_depth_quality_presets():
    o = skysweep.DepthOptions(quality="accurate", scale=1.0)
    assert o.matching_upsampling == 2 and o.bilinear_sampling and o.scale == 1.0
    assert sum(s.num_planes for s in skysweep.DepthOptions(quality="fast").plane_sets) == 64
    assert skysweep.DepthOptions(quality="accurate", matching_upsampling=1).matching_upsampling == 1
    with pytest.raises(ValueError, match="quality must be"):
        skysweep.DepthOptions(quality="best")


def test_key_frame_job(flight, tmp_path):
    o = skysweep.make_run_options(flight / "sparse", flight / "images", tmp_path, full=True)
    job = skysweep.KeyFrameJob(o)
    plan = job.plan()
    assert [t["index"] for t in plan] == [2, 3, 4] and job.num_frames == 7
    assert plan[0]["views"] == ["000000.png", "000001.png", "000003.png", "000004.png"]
    with pytest.raises(ValueError, match="two frames on either side"):
        job.run(1)
    k = json.loads(job.run(3))
    assert k["name"] == "000003.png" and (tmp_path / "000003" / "depth.pfm").exists()
    job.write_run_files([json.dumps(k)], 1.0)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [f["name"] for f in summary["key_frames"]] == ["000003.png"]


def shipped_model():
    """The shipped detector's path; skips the test without one."""
    model = skysweep.default_model_path()
    if not model:
        pytest.skip("no shipped detector model")
    return model


@pytest.mark.skipif(not skysweep.HAVE_TORCH, reason="built without LibTorch")
def test_detector_matches_pipeline(tmp_path):
    model = shipped_model()
    opts = dict(frames=5, width=640, height=360, render={"shadows": False, "supersampling": 1})
    skysweep.synth.write_flight(str(tmp_path / "flight"), seed=1, **opts)
    image = skysweep.synth.render_flight(seed=1, **opts)[2]["image"]  # = images/000002.png
    det = skysweep.Detector(model, score_threshold=0.5, num_threads=2)
    boxes = det.detect(image)
    assert boxes, "no building found in a synthetic town frame"
    for b in boxes:
        assert len(b) == 5 and 0 <= b[0] < b[2] <= 640 and 0 <= b[1] < b[3] <= 360 and b[4] >= 0.5
    assert [b[4] for b in boxes] == sorted((b[4] for b in boxes), reverse=True)
    assert det.config["backbone"]
    # The pipeline's boxes for the same frame (same model, threshold, scale and threads).
    skysweep.run_sequence(tmp_path / "flight" / "sparse", tmp_path / "flight" / "images",
                          tmp_path / "run", model_path=model, num_threads=2)
    rois = json.loads((tmp_path / "run" / "000002" / "rois.json").read_text())["rois"]
    assert len(rois) == len(boxes)
    for r, b in zip(rois, boxes):
        assert np.allclose([r["x0"], r["y0"], r["x1"], r["y1"], r["score"]], b, atol=1e-3)
    # Building outlines: the same boxes, each with polygons inside it; the run's rois.json holds
    # them and mask.png labels them.
    outlined = det.detect_outlines(image)
    assert [o[:5] for o in outlined] == boxes
    if det.has_masks:
        assert any(o[5] for o in outlined)
        for o, r in zip(outlined, rois):
            assert len(o[5]) == len(r.get("outline", []))
            for polygon in o[5]:
                assert len(polygon) >= 3
                for x, y in polygon:
                    assert o[0] - 1e-6 <= x <= o[2] + 1e-6 and o[1] - 1e-6 <= y <= o[3] + 1e-6
        assert (tmp_path / "run" / "000002" / "mask.png").exists()
    else:
        assert all(not o[5] for o in outlined)
    with pytest.raises(OSError, match="no such"):
        skysweep.Detector(str(tmp_path / "missing.skym"))
    with pytest.raises(ValueError, match="uint8"):
        det.detect(image.astype(np.float32))


@pytest.mark.skipif(not skysweep.HAVE_TORCH, reason="built without LibTorch")
def test_run_detect_writes_what_the_cli_writes(tmp_path):
    model = shipped_model()
    opts = dict(frames=5, width=640, height=360, render={"shadows": False, "supersampling": 1})
    skysweep.synth.write_flight(str(tmp_path / "flight"), seed=1, **opts)
    image = tmp_path / "flight" / "images" / "000002.png"
    (tmp_path / "py").mkdir()
    (tmp_path / "cli").mkdir()
    out = skysweep.run_detect(model, image, tmp_path / "py" / "rois.json",
                              overlay_path=tmp_path / "py" / "overlay.png", num_threads=2)
    rois = json.loads((tmp_path / "py" / "rois.json").read_text())
    assert out["num_buildings"] == len(out["rois"]) == len(rois["rois"]) > 0
    assert (out["width"], out["height"]) == (rois["width"], rois["height"]) == (640, 360)
    assert out["out_path"] == str(tmp_path / "py" / "rois.json")
    assert out["overlay_path"] == str(tmp_path / "py" / "overlay.png")
    mask = tmp_path / "py" / "rois_mask.png"  # models with a mask head
    assert out["mask_path"] == (str(mask) if mask.exists() else None)
    subprocess.run([skysweep_binary(), "detect", "--model", model, "--image", str(image),
                    "--out", str(tmp_path / "cli" / "rois.json"),
                    "--overlay", str(tmp_path / "cli" / "overlay.png"), "--threads", "2"],
                   check=True, stdout=subprocess.DEVNULL)
    written = sorted(p.name for p in (tmp_path / "py").iterdir())
    assert written == sorted(p.name for p in (tmp_path / "cli").iterdir())
    for name in written:
        assert filecmp.cmp(tmp_path / "py" / name, tmp_path / "cli" / name, shallow=False), name
    with pytest.raises(ValueError, match="boxes_path"):
        skysweep.run_detect(model, image, tmp_path / "bad.json",
                            boxes_path=tmp_path / "py" / "rois.json", masks=False)
    with pytest.raises(ValueError, match="NMS method"):
        skysweep.run_detect(model, image, tmp_path / "bad.json", nms="soft")
    with pytest.raises(OSError, match="no such"):
        skysweep.run_detect(tmp_path / "missing.skym", image, tmp_path / "bad.json")
    assert not (tmp_path / "bad.json").exists()


@pytest.mark.skipif(not skysweep.HAVE_TORCH, reason="built without LibTorch")
def test_buildings_carried_between_key_frames(tmp_path):
    model = shipped_model()
    opts = dict(frames=11, width=640, height=360, render={"shadows": False, "supersampling": 1})
    skysweep.synth.write_flight(str(tmp_path / "flight"), seed=1, **opts)
    skysweep.run_sequence(tmp_path / "flight" / "sparse", tmp_path / "flight" / "images",
                          tmp_path / "run", model_path=model, num_threads=2, key_every=2,
                          detect_every=3, new_view_share=1.0)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    ks = summary["key_frames"]
    assert [k["rois_from"] for k in ks] == ["first", "carried", "carried", "schedule"]
    assert summary["options"]["detect_every"] == 3
    first = json.loads((tmp_path / "run" / ks[0]["name"][:-4] / "rois.json").read_text())["rois"]
    assert first and all(r["building_id"] > 0 and "carried" not in r for r in first)
    ids = {r["building_id"] for r in first}
    assert len(ids) == len(first)  # one id per building
    carried = json.loads((tmp_path / "run" / ks[1]["name"][:-4] / "rois.json").read_text())["rois"]
    assert carried and all(r["carried"] for r in carried)
    assert {r["building_id"] for r in carried} <= ids  # the same buildings, same ids
    assert ks[1]["num_carried"] == len(carried) and "detect" not in ks[1]["timings_ms"]
    for r in carried:
        assert len(r["outline"]) == 1 and len(r["outline"][0]) >= 3  # the projected hull
    # The detector's key-frame keeps the ids of the buildings it finds again.
    again = json.loads((tmp_path / "run" / ks[3]["name"][:-4] / "rois.json").read_text())["rois"]
    assert ids & {r["building_id"] for r in again}
    assert ks[3]["building_ids"] == [r["building_id"] for r in again]
    # detect_every 1: every key-frame detects, no ids.
    skysweep.run_sequence(tmp_path / "flight" / "sparse", tmp_path / "flight" / "images",
                          tmp_path / "each", model_path=model, num_threads=2, key_every=2,
                          detect_every=1)
    each = json.loads((tmp_path / "each" / "summary.json").read_text())["key_frames"]
    assert all(k["rois_from"] == "detector" and k["num_carried"] == 0 for k in each)
    with pytest.raises(ValueError, match="detect_every"):
        skysweep.run_sequence(tmp_path / "flight" / "sparse", tmp_path / "flight" / "images",
                              tmp_path / "bad", detect_every=0)


@pytest.mark.skipif(skysweep.HAVE_TORCH, reason="built with LibTorch")
def test_detector_absent_without_torch():
    with pytest.raises(RuntimeError, match="without LibTorch"):
        skysweep.Detector("model.skym")
