// How a session explored a scene: per object and per face, the fraction of the surface the
// fingertips' contacts came within the contact radius of, contact time and time to first touch
// (definitions: docs/EXPLORATION.md, "Analysing a session"). Pure computation on a loaded scene
// and decoded contacts; hapticd-explore prints it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "hapticd/collision/scene.hpp"
#include "hapticd/daemon/bag/contacts.hpp"

namespace hapticd::tools::explore {

namespace bag = hapticd::daemon::bag;

struct CoverageOptions {
  double contact_radius_m = 0.008;  ///< a surface point within this of a contact point is covered
  /// ... and facing the same way: its face's normal within this angle of the contact's normal
  /// (either side: the touch world's surfaces are two-sided).
  double max_normal_angle_deg = 60.0;
  /// Faces: triangles sharing an edge whose normals are within this angle of the face's first.
  double face_angle_deg = 20.0;
  /// Surface sample spacing as a fraction of the contact radius (each triangle is cut into n^2
  /// equal sub-triangles whose centres are tested), coarser if the scene needs more samples than
  /// max_samples.
  double sample_spacing_fraction = 0.05;
  std::size_t max_samples = 40'000'000;
  /// A gap between two contacts messages longer than this counts as this much contact time.
  double max_gap_s = 0.1;
};

struct FaceCoverage {
  std::size_t triangles = 0;
  double area_m2 = 0.0;
  double covered_m2 = 0.0;
  double normal[3] = {0, 0, 0};    ///< world-frame normal of its first triangle
  double centre_m[3] = {0, 0, 0};  ///< area-weighted centroid, world frame
  [[nodiscard]] double fraction() const noexcept { return area_m2 > 0 ? covered_m2 / area_m2 : 0; }
};

struct ObjectCoverage {
  std::string name;
  double area_m2 = 0.0;
  double covered_m2 = 0.0;
  std::vector<FaceCoverage> faces;  ///< in order of their first triangle
  std::size_t contact_points = 0;   ///< contact samples on it (before thinning)
  double contact_time_s = 0.0;      ///< time with at least one fingertip on it
  double first_touch_s = -1.0;      ///< from the first contacts message; -1: never touched
  [[nodiscard]] double fraction() const noexcept { return area_m2 > 0 ? covered_m2 / area_m2 : 0; }
};

struct SessionCoverage {
  std::vector<ObjectCoverage> objects;  ///< the scene's objects, in file order
  std::size_t messages = 0;             ///< contacts messages analysed
  double duration_s = 0.0;              ///< first to last contacts message
  double sample_spacing_m = 0.0;        ///< what the surface sampling used
};

/// Groups the triangles of `mesh` (world frame after `pose`) into faces: a face grows from its
/// first unassigned triangle across shared edges (vertices welded at 1 um) to triangles whose
/// normal is within `face_angle_deg` of that first triangle's (either orientation). Returns the
/// face index of each triangle.
std::vector<std::size_t> group_faces(const collision::Mesh& mesh, double face_angle_deg);

/// The coverage of `scene` by `contacts` (ordered by seq). Throws std::runtime_error naming the
/// message's row id for a contact on an object the scene does not have, or with a point or
/// normal that is not finite (or a normal not of unit length).
SessionCoverage analyse(const collision::Scene& scene,
                        const std::vector<bag::ContactsRecord>& contacts,
                        const CoverageOptions& options = {});

}  // namespace hapticd::tools::explore
