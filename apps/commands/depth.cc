// `skysweep depth`: selective multi-view depth of one reference image. Parses the options into a
// pipeline::DepthRequest and calls pipeline::RunDepth (which reads the inputs, runs the engine and
// writes depth.pfm, depth.png, confidence.pfm, depth.ply and run.json into --out).
#include <CLI/CLI.hpp>
#include <iomanip>
#include <iostream>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/pipeline/depth_job.h"

namespace skysweep::apps {

int RunDepthCommand(int argc, char** argv) {
  pipeline::DepthRequest r;
  DepthFlags depth_flags;
  CLI::App app("Selective multi-view plane-sweep depth of one reference image.", "skysweep depth");
  app.add_option("--sparse", r.sparse_dir, "COLMAP sparse model folder (text or binary)")
      ->required();
  app.add_option("--images", r.images_dir, "folder with the model's images")->required();
  app.add_option("--ref", r.reference, "reference image name")->required();
  app.add_option("--views", r.views,
                 "matching views ref-2,ref-1,ref+1,ref+2 (default: two before and two after the "
                 "reference in name order)")
      ->delimiter(',')
      ->expected(4);
  app.add_option("--rois", r.rois_path, "RoI JSON in input-image pixels (default: full image)");
  app.add_flag("--mask-filter,!--no-mask-filter", r.mask_filter,
               "inside boxes with an outline keep depth on the outline only (default on)");
  AddDepthFlags(app, &r.depth, &r.depth.num_threads, &depth_flags);
  app.add_option("--ply-stride", r.ply_stride, "write every N-th pixel into depth.ply")
      ->capture_default_str();
  app.add_option("--out", r.out_dir, "output folder")->required();
  if (const int code = ParseCommandLine(app, argc, argv, "depth"); code >= 0) return code;
  depth_flags.Apply(&r.depth, &r.min_depth, &r.max_depth);

  // The fields of DepthRequest as the flags above.
  const FieldFlags flags = WithDepthFieldFlags({{"sparse_dir", "--sparse"},
                                                {"images_dir", "--images"},
                                                {"reference", "--ref"},
                                                {"views", "--views"},
                                                {"rois_path", "--rois"},
                                                {"mask_filter", "--mask-filter"},
                                                {"ply_stride", "--ply-stride"},
                                                {"out_dir", "--out"}});
  const pipeline::DepthRunResult out = WithFlagNames(flags, [&] { return pipeline::RunDepth(r); });

  const depth::DepthResult& d = out.depth;
  std::cout << "depth of " << out.reference << ": " << d.depth.width() << "x" << d.depth.height()
            << ", " << out.valid_pixels << " valid pixels, RoI share " << std::fixed
            << std::setprecision(3) << d.roi_area_share << ", " << std::setprecision(1)
            << d.timings.TotalMs() << " ms (";
  for (std::size_t i = 0; i < d.timings.stages.size(); ++i) {
    std::cout << (i ? ", " : "") << d.timings.stages[i].first << " " << d.timings.stages[i].second;
  }
  std::cout << ")\nwrote depth.pfm, depth.png, confidence.pfm, depth.ply (" << out.ply_points
            << " points), run.json to " << r.out_dir << "\n";
  return 0;
}

}  // namespace skysweep::apps
