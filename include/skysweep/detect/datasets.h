// Readers for detector training / evaluation data: COCO JSON (what `skysweep synth dataset`
// writes), Pascal VOC XML annotations and Cityscapes gtFine polygons (converted to building boxes,
// as the paper did), and a box CSV over image regions (the Inria crop's quadrant split).
// All boxes come out in the image's pixel coordinates (roi.h), clipped to the image / region.
#pragma once

#include <string>
#include <vector>

#include "skysweep/core/roi.h"

namespace skysweep::detect {

struct DetectionSample {
  std::string image_path;
  int width = 0, height = 0;  // of the (cropped) sample
  // Optional crop of the image file: the sample is the region [x0,x1) x [y0,y1); boxes are
  // relative to the region's top-left corner. Empty = the whole image.
  PixelRect crop;
  std::vector<Roi> boxes;    // with the object's outline (Roi::outline) where the format has one
  std::vector<bool> ignore;  // same size as boxes (crowd / difficult / ignore flags)
};

// COCO: "images" [{id, file_name, width, height}], "annotations" [{image_id, bbox [x,y,w,h],
// category_id, iscrowd?, ignore?, segmentation?}], optional "categories". Polygon segmentations
// become the box's outline (run-length encoded ones are not read). `category_names` filters
// annotations by category name (empty = all). Images without annotations are kept (pure negatives).
// File names are resolved against `images_dir` (empty = the JSON's folder).
std::vector<DetectionSample> ReadCocoDataset(const std::string& json_path,
                                             const std::string& images_dir = "",
                                             const std::vector<std::string>& category_names = {});

// One Pascal VOC XML file: <filename>, <size><width><height>, <object><name><difficult>
// <bndbox><xmin>... (1-based inclusive VOC pixels -> [xmin - 1, xmax)). `class_names` filters
// objects by <name> (empty = all). The image is <images_dir>/<filename>.
DetectionSample ReadVocAnnotation(const std::string& xml_path, const std::string& images_dir,
                                  const std::vector<std::string>& class_names = {});
// Every *.xml of `annotations_dir`, sorted by name.
std::vector<DetectionSample> ReadVocDataset(const std::string& annotations_dir,
                                            const std::string& images_dir,
                                            const std::vector<std::string>& class_names = {});

// One Cityscapes gtFine_polygons.json: {"imgWidth", "imgHeight", "objects": [{"label",
// "polygon": [[x, y], ...]}]}; each polygon whose label is in `labels` becomes its bounding box.
// Labels ending in "group" (e.g. "buildinggroup") are kept and flagged ignore.
DetectionSample ReadCityscapesPolygons(const std::string& json_path, const std::string& image_path,
                                       const std::vector<std::string>& labels = {"building"});
// Walks <gtfine_dir>/<city>/*_gtFine_polygons.json; images from
// <images_dir>/<city>/<stem>_leftImg8bit.png.
std::vector<DetectionSample> ReadCityscapesDataset(const std::string& gtfine_dir,
                                                   const std::string& images_dir,
                                                   const std::vector<std::string>& labels = {
                                                       "building"});

// Boxes from a CSV with a header holding xmin,ymin,xmax,ymax[,area_px] columns (pixel edges,
// max exclusive) over one image; one sample per region. A box belongs to the region holding its
// centre and is clipped to it; boxes with area_px (or clipped area) < min_area are dropped.
std::vector<DetectionSample> ReadBoxCsvRegions(const std::string& csv_path,
                                               const std::string& image_path,
                                               const std::vector<PixelRect>& regions,
                                               double min_area);

// Writes samples as a COCO JSON (bbox [x, y, w, h], category "building", iscrowd from ignore).
std::string SamplesToCocoJson(const std::vector<DetectionSample>& samples);

}  // namespace skysweep::detect
