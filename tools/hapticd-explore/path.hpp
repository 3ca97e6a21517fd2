// A guide path from recorded sessions (hapticd-explore path; docs/EXPLORATION.md, "Guide paths
// from sessions"): one fingertip's track through the bags' /hapticd/contacts messages, joined in
// the order given, resampled to an even spacing, smoothed, and written in the guide path format
// the daemon loads (config/paths/README.md). Pure computation; hapticd-explore reads and writes.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "hapticd/daemon/bag/contacts.hpp"

namespace hapticd::tools::explore {

struct PathOptions {
  std::size_t finger = 1;           ///< 0 thumb .. 4 little; 1, the index, is the guided one
  double spacing_m = 0.01;          ///< between the path's points
  double smooth_m = 0.02;           ///< half-width of the moving average along the track
  double corridor_radius_m = 0.02;  ///< written into the file
  double max_jump_m = 0.1;          ///< consecutive samples of one bag farther apart: an error
};

/// The track of `options.finger` in one bag's contacts (ordered by seq): its proxy point (where
/// the fingertip was rendered: on a surface it touched, never inside one) per message. Throws
/// std::runtime_error naming `source` and the message's row id for a point that is not finite,
/// beyond 5 m, or farther than max_jump_m from the one before; and naming `source` when the
/// track has no motion (all its points within spacing_m of the first).
std::vector<Eigen::Vector3d> fingertip_track(const std::vector<daemon::bag::ContactsRecord>& c,
                                             const std::string& source, const PathOptions& options);

/// Points `spacing_m` apart along the polyline `p` by arc length, its first and last kept (the
/// last step shorter, or merged when under half a spacing).
std::vector<Eigen::Vector3d> resample(const std::vector<Eigen::Vector3d>& p, double spacing_m);

/// Each point the mean of the points within `half_width` places of it (fewer near the ends, so
/// that the ends stay where they are).
std::vector<Eigen::Vector3d> smooth(const std::vector<Eigen::Vector3d>& p, std::size_t half_width);

/// The guide path of the tracks: joined in order, resampled, smoothed, resampled again. Throws
/// std::runtime_error when the result has more points than a guide path may (a smaller
/// path or a larger spacing).
std::vector<Eigen::Vector3d> guide_path_points(const std::vector<std::vector<Eigen::Vector3d>>& t,
                                               const PathOptions& options);

/// The guide path file: `comment` lines (each prefixed with "# "), the corridor radius, the
/// header and the points (0.1 um resolution).
std::string guide_path_csv(const std::vector<Eigen::Vector3d>& points, double corridor_radius_m,
                           const std::vector<std::string>& comment);

}  // namespace hapticd::tools::explore
