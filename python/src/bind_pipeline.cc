// Python bindings of the pipeline module: RunOptions (with pickling), _run_sequence
// (`skysweep run`, stopped cleanly by Ctrl-C), KeyFrameJob and default_model_path.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bindings.h"
#include "skysweep/pipeline/key_frame_job.h"
#include "skysweep/pipeline/pipeline.h"

namespace skysweep::python {
namespace {

std::string FollowToString(pipeline::FollowMode m) { return pipeline::ToString(m); }

pipeline::FollowMode FollowFromString(const std::string& s) {
  const std::optional<pipeline::FollowMode> mode = pipeline::FollowModeFromString(s);
  if (!mode) throw py::value_error("follow must be 'off', 'dir' or 'stdin', got '" + s + "'");
  return *mode;
}

py::dict KeyFrameToDict(const pipeline::KeyFrameSummary& k) {
  py::dict d;
  d["name"] = k.name;
  d["index"] = k.index;
  d["num_rois"] = k.num_rois;
  d["roi_area_share"] = k.roi_area_share;
  d["depth_range"] = py::make_tuple(k.min_depth, k.max_depth);
  d["timings_ms"] = TimingsToDict(k.timings);
  d["latency_ms"] = k.latency_ms;
  d["full_depth_ms"] = k.full_depth_ms;
  d["selective_speedup"] = k.speedup;
  d["agreement_within_one_plane"] = k.agreement;
  return d;
}

py::dict RunSummaryToDict(const pipeline::RunSummary& s) {
  py::list frames, skipped;
  for (const auto& k : s.key_frames) frames.append(KeyFrameToDict(k));
  for (const auto& f : s.skipped_frames) {
    py::dict d;
    d["name"] = f.name;
    d["reason"] = f.reason;
    skipped.append(d);
  }
  py::dict d;
  d["key_frames"] = frames;
  d["frames_seen"] = s.frames_seen;
  d["skipped_frames"] = skipped;
  d["interrupted"] = s.interrupted;
  d["resumed_key_frames"] = s.resumed_key_frames;
  d["total_s"] = s.total_s;
  return d;
}

pipeline::KeyFrameOutputs OutputsFromString(const std::string& list) {
  pipeline::KeyFrameOutputs outputs;
  ThrowIfInvalid(pipeline::KeyFrameOutputs::FromString(list, &outputs));  // ValueError, .field
  return outputs;
}

void CheckRunOptions(const pipeline::RunOptions& o) {
  ThrowIfInvalid(o.Validate());  // ValueError with .field
  RequirePath(o.sparse_dir, "sparse model folder");
  RequirePath(o.images_dir, "images folder");
}

// RunPipeline on a thread of its own, so that Ctrl-C (KeyboardInterrupt) stops it cleanly after
// the current stage, as in the CLI: finished key-frames, summary.json and report.html stay.
py::dict RunSequence(const pipeline::RunOptions& options) {
  CheckRunOptions(options);
  std::atomic<bool> stop{false};
  std::mutex mutex;
  std::condition_variable cv;
  bool done = false;
  pipeline::RunSummary summary;
  std::exception_ptr error;
  std::thread worker([&] {
    try {
      summary = pipeline::RunPipeline(options, &stop);
    } catch (...) {
      error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(mutex);
    done = true;
    cv.notify_all();
  });
  bool interrupted = false;
  while (true) {
    {
      py::gil_scoped_release release;
      std::unique_lock<std::mutex> lock(mutex);
      if (cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return done; })) break;
    }
    if (!interrupted && PyErr_CheckSignals() != 0) {
      interrupted = true;  // the exception stays set until the run has stopped
      stop = true;
    }
  }
  worker.join();
  if (interrupted) throw py::error_already_set();
  if (error) FileCall([&] { std::rethrow_exception(error); });
  return RunSummaryToDict(summary);
}

void BindRunOptions(py::module_& m) {
  using pipeline::RunOptions;
  py::class_<RunOptions>(m, "RunOptions", R"doc(
Options of run_sequence (`skysweep run`); construct with keyword arguments. Paths: sparse_dir,
images_dir, out_dir, model_path (empty = shipped model), rois_dir (RoI files instead of the
detector). full = whole image without detection. mask_filter: inside boxes with a building
outline only the outline keeps its depth. depth: DepthOptions (its min/max depth are set
per key-frame). follow: 'off', 'dir' or 'stdin'. city_model (.obj / .gml) and city_transform
(transform.json): change detection against the model (change.json per key-frame, changes.json);
change_options: its options as a JSON text (change/change.h ChangeOptions). resume: continue an
interrupted run into out_dir (its finished key-frames are kept).)doc")
      .def(py::init([](const py::kwargs& kwargs) {
        auto o = std::make_unique<RunOptions>();
        SetFields(py::cast(o.get(), py::return_value_policy::reference), kwargs, "RunOptions");
        return o;
      }))
      .def_readwrite("sparse_dir", &RunOptions::sparse_dir)
      .def_readwrite("images_dir", &RunOptions::images_dir)
      .def_readwrite("out_dir", &RunOptions::out_dir)
      .def_readwrite("resume", &RunOptions::resume)
      .def_readwrite("model_path", &RunOptions::model_path)
      .def_readwrite("rois_dir", &RunOptions::rois_dir)
      .def_readwrite("key_every", &RunOptions::key_every)
      .def_readwrite("detect_every", &RunOptions::detect_every)
      .def_readwrite("new_view_share", &RunOptions::new_view_share)
      .def_readwrite("score_threshold", &RunOptions::score_threshold)
      .def_readwrite("detect_scale", &RunOptions::detect_scale)
      .def_readwrite("full", &RunOptions::full)
      .def_readwrite("compare_full", &RunOptions::compare_full)
      .def_readwrite("mask_filter", &RunOptions::mask_filter)
      .def_property(
          "follow", [](const RunOptions& o) { return FollowToString(o.follow); },
          [](RunOptions& o, const std::string& s) { o.follow = FollowFromString(s); })
      .def_readwrite("follow_idle_timeout_s", &RunOptions::follow_idle_timeout_s)
      .def_readwrite("follow_poll_s", &RunOptions::follow_poll_s)
      .def_readwrite("follow_max_backlog", &RunOptions::follow_max_backlog)
      .def_readwrite("min_depth", &RunOptions::min_depth)
      .def_readwrite("max_depth", &RunOptions::max_depth)
      .def_readwrite("depth", &RunOptions::depth)
      .def_readwrite("num_threads", &RunOptions::num_threads)
      .def_readwrite("write_report", &RunOptions::write_report)
      .def_property(
          "outputs", [](const RunOptions& o) { return o.outputs.ToString(); },
          [](RunOptions& o, const std::string& list) { o.outputs = OutputsFromString(list); },
          "files per key-frame: comma-separated depth, confidence, ply, png, overlay or all")
      .def_readwrite("decode_ahead_frames", &RunOptions::decode_ahead_frames)
      .def_readwrite("background_writes", &RunOptions::background_writes)
      .def_readwrite("city_model", &RunOptions::city_model)
      .def_readwrite("city_transform", &RunOptions::city_transform)
      .def_readwrite("city_model_depth_scale", &RunOptions::city_model_depth_scale,
                     "depth scale of a run with a city model, (0, 1]; 0 = depth.scale")
      .def_property(
          "change_options", [](const RunOptions& o) { return nlohmann::json(o.change).dump(); },
          [](RunOptions& o, const std::string& text) {
            o.change = nlohmann::json::parse(text).get<change::ChangeOptions>();
          })
      .def(
          "validate", [](const RunOptions& o) { return o.Validate().message(); },
          "Empty string when valid, else one line naming the field at fault.")
      .def(py::pickle([](const RunOptions& o) { return py::make_tuple(nlohmann::json(o).dump()); },
                      [](const py::tuple& t) {
                        return nlohmann::json::parse(t[0].cast<std::string>()).get<RunOptions>();
                      }));
}

void BindKeyFrameJob(py::module_& m) {
  using pipeline::RunOptions;
  py::class_<pipeline::KeyFrameJob>(m, "KeyFrameJob", R"doc(
One key-frame of run_sequence at a time (what skysweep.distributed runs as a task): plan() lists
the key-frames, run(index) writes out_dir/<frame>/ with the same bytes run_sequence writes and
returns its summary as JSON text, write_run_files(summaries, total_s) writes summary.json and
report.html. The detector is loaded once per process.)doc")
      .def(py::init([](const RunOptions& o) {
             CheckRunOptions(o);
             py::gil_scoped_release release;
             return FileCall([&] { return std::make_unique<pipeline::KeyFrameJob>(o); });
           }),
           py::arg("options"))
      .def_property_readonly("num_frames", &pipeline::KeyFrameJob::num_frames)
      .def_property_readonly("options", &pipeline::KeyFrameJob::options)
      .def("plan",
           [](const pipeline::KeyFrameJob& job) {
             py::list out;
             for (const auto& t : FileCall([&] { return job.Plan(); })) {
               py::dict d;
               d["name"] = t.name;
               d["index"] = t.index;
               d["views"] = t.views;
               d["out_subdir"] = t.out_subdir;
               out.append(d);
             }
             return out;
           })
      .def(
          "run",
          [](pipeline::KeyFrameJob& job, int index) {
            const int n = job.num_frames();
            if (index < 2 || index + 2 >= n) {  // bad input, not a file problem: ValueError
              throw py::value_error("key-frame index " + std::to_string(index) +
                                    " needs two frames on either side (sequence of " +
                                    std::to_string(n) + " frames)");
            }
            py::gil_scoped_release release;
            return FileCall([&] { return pipeline::KeyFrameSummaryToJson(job.Run(index)); });
          },
          py::arg("index"))
      .def(
          "write_run_files",
          [](pipeline::KeyFrameJob& job, const std::vector<std::string>& summaries,
             double total_s) {
            std::vector<pipeline::KeyFrameSummary> ks;
            for (const auto& s : summaries) ks.push_back(pipeline::KeyFrameSummaryFromJson(s));
            py::gil_scoped_release release;
            FileCall([&] { job.WriteRunFiles(ks, total_s); });
          },
          py::arg("summaries"), py::arg("total_s"));
}

}  // namespace

void BindPipeline(py::module_& m) {
  BindRunOptions(m);
  m.def("_run_sequence", &RunSequence, py::arg("options"));
  BindKeyFrameJob(m);
  m.def("default_model_path", &pipeline::DefaultModelPath,
        "The shipped detector model ($SKYSWEEP_MODEL first); empty when none is found.");
}

}  // namespace skysweep::python
