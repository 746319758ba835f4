# module io: COLMAP / Strecha models, images, depth maps, point clouds, RoI JSON.
skysweep_add_library(io
  SOURCES depth_io.cc image_io.cc model_info.cc opencv_image.cc point_cloud.cc roi_json.cc
          roi_mask.cc
          sparse_model.cc strecha.cc
  DEPS skysweep::core nlohmann_json::nlohmann_json
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs)

skysweep_add_test(io_test
  SOURCES sparse_model_test.cc depth_io_test.cc image_io_test.cc roi_json_test.cc roi_mask_test.cc
          point_cloud_test.cc model_info_test.cc strecha_test.cc
  DEPS skysweep::io opencv_core opencv_imgcodecs
  LABELS unit)

skysweep_add_test(io_data_test
  SOURCES strecha_data_test.cc
  DEPS skysweep::io
  LABELS data)
