// Opposition contacts (thumb tip on a fingertip) and the `opposition` method that uses them.
//
// A contact is a constraint the seven poses do not give: the thumb's and the finger's distal end
// spheres (the hand model's fingertips with their distal capsule radii) touch. The method starts
// from the weighted solution of the seven poses and refines the gain and offset of the thumb's
// four sensors and of the touched fingers' flexion sensors so that, through the hand model's
// forward kinematics, the calibrated tips meet in every captured contact, with the weighted
// method's targets and gain prior as the prior (a MAP fit, Levenberg-Marquardt).
#pragma once

#include <vector>

#include "hapticd/calibration/calibration.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/calibration/solver.hpp"
#include "hapticd/hand_model/kinematics.hpp"

namespace hapticd::calib {

/// Gap between the surfaces of the thumb's and `finger`'s distal end spheres (m): the distance
/// between the two fingertips of the hand model less the two distal radii. 0 when they touch,
/// negative when they overlap. Angles in Sensor order with the DIPs filled in. `finger` must not
/// be the thumb (returns NaN then). noexcept, no allocation.
double opposition_gap_m(const hand::HandGeometry& geometry, const hand::SensorAngles& angles,
                        hand::Finger finger) noexcept;

/// One captured opposition contact: the thumb tip on `finger`'s tip, the robust raw value of
/// every sensor (Sensor order, counts) as PoseCapture::estimate() gives it.
struct OppositionRaw {
  hand::Finger finger = hand::Finger::kIndex;
  hand::SensorAngles raw{};
};

struct OppositionSettings {
  /// How far from touching people's captured contacts are, sd (m): pads deform, contacts are
  /// not exactly tip on tip.
  double contact_sd_m = 0.002;
  int max_iterations = 30;
};

/// The `opposition` method: solve(profile, glove, captures, Method::kWeighted, ...) and, when that
/// succeeds, the refinement above with `contacts` in `geometry` (the user's hand). Issues of the
/// weighted solution are returned as they are (nothing refined). A refined sensor whose gain
/// leaves the plausible range (GloveProfile::gain_ratio_min/max) keeps its weighted values.
/// meta.method is "opposition". Throws std::invalid_argument on a bad sensor count, resolution or
/// a contact on the thumb itself.
SolveResult solve_opposition(const PoseProfile& profile, const GloveProfile& glove,
                             const std::vector<PoseRaw>& captures,
                             const std::vector<OppositionRaw>& contacts,
                             const hand::HandGeometry& geometry, int sensor_count, int bits,
                             const OppositionSettings& settings = {});

}  // namespace hapticd::calib
