"""skysweep: building-aware selective multi-view plane-sweep depth for oblique aerial images.

The C++ library as a Python module (numpy in and out):

    import skysweep
    model = skysweep.read_model("flight/sparse")
    names = model.image_names()[:5]
    cams = [model.camera(n) for n in names]
    imgs = [imageio.imread(f"flight/images/{n}") for n in names]   # uint8 HxWx3
    lo, hi = skysweep.depth_range_from_points(cams[2], model.points_seen_by(names[2]))
    res = skysweep.DepthEngine(skysweep.DepthOptions(min_depth=lo, max_depth=hi)).run(imgs, cams)
    res.depth  # float32 z-depth at options.scale, 0 = invalid

run_sequence() is `skysweep run`; skysweep.distributed runs many flights on a Dask cluster.
Errors: ValueError (bad input), OSError (files), RuntimeError (internal), with the library's
one-line messages. The GIL is released while the library computes.
"""

import sys as _sys

from ._skysweep import (  # noqa: F401
    HAVE_TORCH,
    Camera,
    ColmapCamera,
    ColmapImage,
    DepthEngine,
    DepthOptions,
    DepthResult,
    KeyFrameJob,
    PlaneSet,
    RunOptions,
    SparseModel,
    allocator_policy,
    default_model_path,
    depth_range_from_points,
    get_num_threads,
    read_model,
    set_log_level,
    set_num_threads,
    simd_level,
    synth,
)
from ._skysweep import __version__  # noqa: F401

_sys.modules[__name__ + ".synth"] = synth

__all__ = [
    "HAVE_TORCH", "Camera", "ColmapCamera", "ColmapImage", "DepthEngine", "DepthOptions",
    "DepthResult", "Detector", "KeyFrameJob", "PlaneSet", "RunOptions", "SparseModel",
    "allocator_policy", "default_model_path", "depth_range_from_points", "get_num_threads", "make_run_options",
    "read_model", "run_detect", "run_sequence", "set_log_level", "set_num_threads", "simd_level",
    "synth",
]

if HAVE_TORCH:
    from ._skysweep import Detector, run_detect  # noqa: F401
else:
    _NO_TORCH = ("this skysweep was built without LibTorch (SKYSWEEP_WITH_TORCH=OFF): "
                 "the detector is not available")

    class Detector:
        """Faster R-CNN building detector: not available, this skysweep was built without
        LibTorch (SKYSWEEP_WITH_TORCH=OFF). Use full-image depth or RoI files instead."""

        def __init__(self, *args, **kwargs):
            raise RuntimeError(_NO_TORCH)

    def run_detect(*args, **kwargs):
        """`skysweep detect`: not available without LibTorch (see Detector)."""
        raise RuntimeError(_NO_TORCH)


def make_run_options(sparse_dir, images_dir, out_dir, depth=None, **options):
    """RunOptions from keyword arguments (the fields of RunOptions); `depth` a DepthOptions or a
    dict of its fields."""
    o = RunOptions(**options)
    o.sparse_dir = str(sparse_dir)
    o.images_dir = str(images_dir)
    o.out_dir = str(out_dir)
    if depth is not None:
        o.depth = depth if isinstance(depth, DepthOptions) else DepthOptions(**depth)
    return o


def run_sequence(sparse_dir, images_dir, out_dir, depth=None, **options):
    """`skysweep run`: for each key-frame of the sequence (two frames on either side), detect
    buildings, estimate depth inside the boxes and write out_dir/<frame>/ (rois.json,
    detections.png, depth.pfm, depth.png, confidence.pfm, points.ply), summary.json and
    report.html.

    Keyword options are the fields of RunOptions: model_path, rois_dir, key_every,
    score_threshold, detect_scale, full, compare_full, follow ('off' | 'dir' | 'stdin'),
    min_depth, max_depth, num_threads, write_report; depth is a DepthOptions (or a dict of its
    fields). Returns the run summary as a dict. Ctrl-C stops after the current stage and raises
    KeyboardInterrupt with the finished key-frames written.
    """
    return _skysweep_run(make_run_options(sparse_dir, images_dir, out_dir, depth, **options))


from ._skysweep import _run_sequence as _skysweep_run  # noqa: E402
