// Real data: Strecha Herz-Jesu-P8 (../shared/data/herzjesu-p8). Skipped when absent.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <filesystem>
#include <iostream>

#include "skysweep/io/sparse_model.h"
#include "skysweep/io/strecha.h"
#include "test_util.h"

namespace skysweep {
namespace {

namespace fs = std::filesystem;
using ::skysweep::testing::TempDir;

const std::string kDataSet = std::string(SKYSWEEP_SHARED_DATA_DIR) + "/herzjesu-p8";

TEST(StrechaDataTest, HerzJesuImportRoundTripAndGeometry) {
  if (!fs::is_directory(kDataSet)) GTEST_SKIP() << "shared data set not found: " << kDataSet;
  TempDir tmp;
  const SparseModel imported = ImportStrecha(kDataSet);
  WriteSparseModelText(imported, tmp / "sparse");
  const SparseModel model = ReadSparseModel(tmp / "sparse");
  ASSERT_EQ(model.images.size(), 8u);
  const std::vector<int> ids = model.ImageIdsInNameOrder();
  ASSERT_EQ(model.images.at(ids.front()).name, "0000.jpg");
  ASSERT_EQ(model.images.at(ids.back()).name, "0007.jpg");

  std::vector<Camera> cams;
  for (int id : ids) {
    cams.push_back(model.CameraOf(id));
    // The written/read model reproduces the .camera file exactly (up to quaternion round-off).
    const Camera direct =
        ReadStrechaCamera(kDataSet + "/gt_dense_cameras/" + model.images.at(id).name + ".camera");
    EXPECT_LT((cams.back().R() - direct.R()).cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_LT((cams.back().C() - direct.C()).norm(), 1e-9);
    EXPECT_LT((cams.back().K() - direct.K()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_EQ(cams.back().width(), 3072);
    EXPECT_EQ(cams.back().height(), 2048);
  }
  // Least-squares point closest to the eight optical axes: sum_i (I - d d^T)(X - C_i) = 0.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Camera& c : cams) {
    const Eigen::Vector3d d = c.OpticalAxis().normalized();
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += P;
    b += P * c.C();
  }
  const Eigen::Vector3d X = A.ldlt().solve(b);
  double max_miss = 0, min_z = 1e9, max_z = 0, min_base = 1e9, max_base = 0;
  for (const Camera& c : cams) {
    const Eigen::Vector3d d = c.OpticalAxis().normalized();
    const Eigen::Vector3d v = X - c.C();
    const double dist = (v - v.dot(d) * d).norm();
    max_miss = std::max(max_miss, dist);
    min_z = std::min(min_z, c.WorldToCamera(X).z());
    max_z = std::max(max_z, c.WorldToCamera(X).z());
    EXPECT_LT(dist, 2.0) << "optical axis misses the common point by " << dist << " m";
    // The point lies in front of every camera, near the image centre (not behind: R not
    // transposed).
    EXPECT_GT(c.WorldToCamera(X).z(), 15.0);
    EXPECT_LT(c.WorldToCamera(X).z(), 30.0);
  }
  for (std::size_t i = 1; i < cams.size(); ++i) {
    const double baseline = (cams[i].C() - cams[i - 1].C()).norm();
    EXPECT_GE(baseline, 1.9) << i;
    EXPECT_LE(baseline, 3.3) << i;
    min_base = std::min(min_base, baseline);
    max_base = std::max(max_base, baseline);
  }
  std::cout << "herzjesu-p8: optical axes miss their common point by <= " << max_miss
            << " m at z-depth " << min_z << "-" << max_z << " m; consecutive baselines " << min_base
            << "-" << max_base << " m\n";
}

}  // namespace
}  // namespace skysweep
