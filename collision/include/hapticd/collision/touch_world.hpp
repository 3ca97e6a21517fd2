// The touch stage: static scene objects in Bullet, a god-object proxy per fingertip that moves
// toward its tracked point only along collision-free sweeps, sliding on up to three constraint
// planes (Zilles & Salisbury 1995, Ruspini et al. 1997), and the hand's phalanx contacts.
// Per tick: noexcept, no heap allocation, a status code.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "hapticd/collision/scene.hpp"

namespace hapticd::collision {

inline constexpr std::size_t kFingers = 5;     ///< thumb, index, middle, ring, little
inline constexpr std::size_t kPhalanges = 15;  ///< finger * 3 + {0 proximal, 1 middle, 2 distal}
/// Segment id of finger f's fingertip proxy in a Contact (phalanges are 0..14).
inline constexpr std::uint8_t kFingertipSegment0 = 15;
inline constexpr std::size_t kMaxContacts = kFingers + kPhalanges;

/// A finger segment as a capsule, world frame (thumb: metacarpal, proximal, distal).
struct SegmentCapsule {
  Eigen::Vector3d a_m = Eigen::Vector3d::Zero();  ///< proximal end of the axis
  Eigen::Vector3d b_m = Eigen::Vector3d::Zero();  ///< distal end of the axis
  double radius_m = 0.0;                          ///< 0: the segment is not tested
};

/// What the touch stage reads of the hand each tick (filled from hand::HandPose), world frame.
struct HandInput {
  std::array<SegmentCapsule, kPhalanges> phalanges{};
  std::array<Eigen::Vector3d, kFingers> fingertips_m{};  ///< tracked fingertip sphere centres
  std::array<double, kFingers> fingertip_radius_m{};     ///< proxy sphere radius; 0: no proxy
};

/// A contact between a finger segment and a scene object, world frame.
struct Contact {
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();  ///< on the object's surface
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();   ///< unit, from the surface toward the finger
  double depth_m = 0.0;      ///< proxies: how far the tracked point is behind the proxy along the
                             ///< normal; phalanges: capsule penetration (radius - distance)
  std::uint16_t object = 0;  ///< index into Scene::objects
  std::uint8_t segment = 0;  ///< 0..14 phalanx, kFingertipSegment0 + finger for a proxy
};

/// Fixed-size set of this tick's contacts (at most one per proxy and one per phalanx).
struct ContactSet {
  std::array<Contact, kMaxContacts> items{};
  std::uint8_t count = 0;
};

/// The god-object proxy of one fingertip.
struct ProxyState {
  Eigen::Vector3d proxy_m = Eigen::Vector3d::Zero();    ///< proxy sphere centre, world
  Eigen::Vector3d tracked_m = Eigen::Vector3d::Zero();  ///< tracked fingertip centre, world
  double radius_m = 0.0;
  bool in_contact = false;         ///< a surface constrained the proxy this tick
  std::uint8_t planes = 0;         ///< constraint planes used this tick (0..3)
  Contact contact{};               ///< the first surface met this tick; valid when in_contact
  double stiffness_n_per_m = 0.0;  ///< of contact.object; 0 when free
  double damping_n_s_per_m = 0.0;  ///< of contact.object; 0 when free
};

/// Result of one tick. kOk is zero; anything else says what was skipped.
enum class TouchStatus : std::uint8_t {
  kOk = 0,
  kBadInput,    ///< a non-finite or out-of-range input: that proxy/segment kept its last state
  kSlideLimit,  ///< a proxy used every sweep of its budget: it stopped at its last safe point
};
std::string_view touch_status_name(TouchStatus s) noexcept;

/// Tolerances, all for millimetre-scale contact (the world is kept in millimetres inside Bullet).
struct TouchConfig {
  double skin_m = 1.0e-5;        ///< a proxy stops this far (along its path) before a surface
  int max_sweeps = 4;            ///< sweeps per proxy per tick (3 planes + the last slide)
  bool phalanx_contacts = true;  ///< test the 15 phalanx capsules each tick
  double max_abs_coordinate_m = 100.0;  ///< inputs beyond this are rejected as bad input
  /// Candidate caches (temporal coherence), one per fingertip proxy and one per phalanx: the
  /// triangles within a ball around a query are gathered once, and every later query that lies
  /// inside that ball (a proxy's swept sphere, a phalanx capsule) scans only them. Results are
  /// the same with and without (tests compare); without, every query walks the BVH.
  bool candidate_cache = true;
  double candidate_cache_margin_m =
      0.002;  ///< how far a ball reaches past the query that filled it
};

/// Counters of one candidate cache (tests, benchmarks). For a phalanx, "sweeps" are its contact
/// queries.
struct ProxyCacheStats {
  std::uint64_t refills = 0;          ///< times the candidates were gathered anew
  std::uint64_t cached_sweeps = 0;    ///< sweeps answered from the candidates
  std::uint64_t uncached_sweeps = 0;  ///< sweeps that walked the BVH (cache off or overflowing)
  std::uint32_t candidates = 0;       ///< triangles held now
  bool valid = false;                 ///< the cache holds every triangle of its ball
};

/// Result of one sphere sweep.
struct SweepHit {
  bool hit = false;
  double fraction = 1.0;  ///< of the path, where the sphere first touches
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();  ///< touching point on the surface
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();   ///< unit, surface toward the sphere
  int object = -1;
};

/// The immutable part of a touch world, built once per scene (or per view of one, scene_at) and
/// shared by the touch worlds of both hands: each object's vertices in millimetres, its Bullet
/// shape (quantized BVH) and collision object, the query BVH copied out of it with each
/// triangle's normal and bounding sphere, its pose and world box. Nothing in it changes after
/// the build, so any number of TouchWorlds on any threads query it at once (reference_sweep
/// excepted, see there); it lives as long as the last of them (shared_ptr<const>).
class TouchScene {
 public:
  /// Builds it (allocates, throws SceneError naming the scene or the object: no objects or more
  /// than kMaxSceneObjects, a BVH Bullet could not build or that fails its checks).
  static std::shared_ptr<const TouchScene> build(const Scene& scene);
  ~TouchScene();
  TouchScene(const TouchScene&) = delete;
  TouchScene& operator=(const TouchScene&) = delete;

  [[nodiscard]] std::size_t object_count() const noexcept;
  [[nodiscard]] const std::string& object_name(std::size_t i) const;  ///< throws out_of_range
  [[nodiscard]] std::size_t triangle_count() const noexcept;          ///< of every object
  /// Bytes held: the vertex and index copies, the query BVH and per-triangle data (capacities),
  /// Bullet's quantized BVH nodes and subtree headers, the objects' fixed-size records.
  [[nodiscard]] std::size_t memory_bytes() const noexcept;

 private:
  struct Impl;
  TouchScene();
  std::unique_ptr<Impl> impl_;
  friend class TouchWorld;
};

/// The touch world of one hand in one scene: the hand's proxies, candidate caches, contacts and
/// counters over a TouchScene it shares (both hands in one scene: two TouchWorlds on one
/// TouchScene, docs/TOUCH.md "Two hands"). Build it off the servo thread (allocates, throws);
/// then update() each tick.
class TouchWorld {
 public:
  /// One hand's world with a TouchScene of its own (TouchScene::build(scene)).
  explicit TouchWorld(const Scene& scene, const TouchConfig& config = {});
  /// One hand's world over a shared scene (the other hand's world may hold the same); throws
  /// SceneError on a null scene or a bad config.
  explicit TouchWorld(std::shared_ptr<const TouchScene> scene, const TouchConfig& config = {});
  ~TouchWorld();
  TouchWorld(const TouchWorld&) = delete;
  TouchWorld& operator=(const TouchWorld&) = delete;

  /// Puts every proxy on its tracked point (start-up, re-enable). Call it where the hand is free.
  void reset(const HandInput& in) noexcept;

  /// Continues the proxies of another world of the same hand (a level of detail or scale switch):
  /// each placed proxy of `previous` moves by `old_to_new` (where the old world's points lie in
  /// this one) and is re-seated outside this world's surfaces: a proxy that was in contact is
  /// lowered onto this surface along its old contact normal from up to kReseatLift_m above, one
  /// that overlaps a surface here is lifted off it the same way; its tracked point is kept (the
  /// hand did not move). The next update() moves it toward the tracked point as usual. Servo
  /// thread: noexcept, no allocation, a bounded number of sweeps (at most 6 probes and 4 lifts a
  /// proxy). Returns how many proxies had to be lifted or lowered.
  std::size_t reseat(const std::array<ProxyState, kFingers>& previous,
                     const Eigen::Affine3d& old_to_new) noexcept;
  /// The first lift of reseat(); it doubles up to three times when the lifted point overlaps.
  static constexpr double kReseatLift_m = 0.02;

  /// One tick: moves every fingertip proxy, then finds the phalanx contacts.
  TouchStatus update(const HandInput& in) noexcept;

  /// Moves one fingertip proxy only (tools, tests); its contacts are not collected.
  TouchStatus update_fingertip(std::size_t finger, const Eigen::Vector3d& tracked_m,
                               double radius_m) noexcept;

  [[nodiscard]] const std::array<ProxyState, kFingers>& proxies() const noexcept;
  [[nodiscard]] const ContactSet& contacts() const noexcept;

  /// Exact sphere sweep against every object (the proxies' narrow phase), noexcept.
  [[nodiscard]] SweepHit sweep(const Eigen::Vector3d& from_m, const Eigen::Vector3d& to_m,
                               double radius_m) const noexcept;
  /// The same sweep through Bullet's btCollisionWorld::convexSweepTest (reference for tests and
  /// benchmarks; GJK conservative advancement, stops within 1 um in this millimetre world).
  /// Bullet's broadphase keeps a scratch stack for it: not from two threads on one TouchScene.
  [[nodiscard]] SweepHit reference_sweep(const Eigen::Vector3d& from_m, const Eigen::Vector3d& to_m,
                                         double radius_m) const;

  /// Finger f's candidate cache counters (all zero for f out of range).
  [[nodiscard]] ProxyCacheStats cache_stats(std::size_t finger) const noexcept;
  /// Phalanx k's candidate cache counters (all zero for k out of range).
  [[nodiscard]] ProxyCacheStats phalanx_cache_stats(std::size_t phalanx) const noexcept;

  [[nodiscard]] std::size_t object_count() const noexcept;
  [[nodiscard]] const std::string& object_name(std::size_t i) const;
  [[nodiscard]] const TouchConfig& config() const noexcept;
  /// The scene this world queries (shared with every other world built on it).
  [[nodiscard]] const std::shared_ptr<const TouchScene>& scene() const noexcept;
  /// Bytes of this hand's own state (proxies, 20 candidate caches, contacts), besides its scene.
  [[nodiscard]] static std::size_t hand_state_bytes() noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hapticd::collision
