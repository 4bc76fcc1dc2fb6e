#pragma once
// The jaw contour of the 68 landmarks (iBUG 0-16) as lines of candidate vertices.
//
// A 2D detector (dlib, any iBUG-trained one) puts the contour points on the face's outline in
// the image: the silhouette of the cheek and jaw, which on a turned face lies forward of the
// anatomical jaw line on the side turned away. A fixed model vertex per contour point is right
// only for a frontal face. So each contour landmark gets a line of vertices: its own vertex,
// then the vertices forward of it across the cheek at its height (in the model's frame), and a
// fit uses, for the pose at hand, the vertex of the line lying furthest outward in the image
// (the "landmark marching" of pose-normalisation work). Frontal, that is the landmark's own
// vertex; on the far side of a turned face it slides onto the cheek's silhouette.
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "model/face_model.h"

namespace auface::model {

inline constexpr int kContourLandmarks = 17;  // iBUG 0 ... 16

struct ContourLines {
  // [17]: line j starts with landmark j's vertex, then one vertex per 2.5 mm of |x| going
  // inwards (the one nearest the horizontal plane of the landmark, within 3 mm of it, and in
  // front of the landmark), down to 60 % of the landmark's |x|. The chin (8) has no line.
  std::vector<std::vector<uint32_t>> lines;
  // Every vertex of every line, ascending, each once.
  std::vector<uint32_t> vertices() const;
};

// The lines of m, from its mean shape. Throws InputError if m has no landmarks.
ContourLines contour_lines(const FaceModel& m);

// The 68 landmark vertices for one face as a detector places them: m.landmarks with each
// contour landmark j replaced by
// the vertex of line j furthest outward in the image, outward meaning along the image
// direction from landmark 0 to landmark 16 for the lines on that side (9 ... 16) and against
// it for the others; the landmark's own vertex wins ties. image_xy(v) gives vertex v's image
// position (any vertex of a line, and the vertices of landmarks 0 and 16).
std::vector<uint32_t> place_detector_landmarks(const FaceModel& m, const ContourLines& c,
                                               const std::function<std::array<double, 2>(uint32_t)>& image_xy);

// The model restricted to some vertex rows, in their order: the fields the assembly reads
// (mean, identity and expression bases, AU masks, and the sizes), nothing else.
FaceModel restrict_rows(const FaceModel& m, const std::vector<uint32_t>& rows);

}  // namespace auface::model
