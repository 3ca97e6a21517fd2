// Both hands in one scene: two TouchWorlds (one per hand) over one TouchScene. Each hand has its
// own proxies, caches and contacts; the scene is built once; a hand's results are bit for bit
// those of a one-hand world given the same inputs, whatever the other hand does.
#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <cstring>
#include <random>
#include <sstream>
#include <string>

#include "alloc_counter.hpp"
#include "hapticd/collision/hand_input.hpp"
#include "hapticd/collision/touch_world.hpp"
#include "hapticd/hand_model/kinematics.hpp"
#include "test_meshes.hpp"

namespace hc = hapticd::collision;
namespace hh = hapticd::hand;
using Eigen::Vector3d;

namespace {

/// A ball and a turned plate under it (two objects, so candidates of both are grouped per object).
hc::Scene ball_and_plate() {
  std::vector<hc::SceneObject> v;
  v.push_back(hc::test::object("ball", hc::test::uv_sphere(0.04, 24, 48), 400.0));
  hc::Mesh plate;
  const int n = 12;
  const double half = 0.07;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j)
      plate.vertices_m.emplace_back(-half + 2.0 * half * i / n, -half + 2.0 * half * j / n, 0.0);
  }
  auto at = [](int i, int j) { return static_cast<std::uint32_t>(i * (n + 1) + j); };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      plate.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      plate.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  }
  hc::SceneObject o = hc::test::object("plate", std::move(plate), 700.0);
  o.spec.pose_in_world = Eigen::Translation3d(0.0, 0.0, -0.03) *
                         Eigen::AngleAxisd(0.3, Vector3d(1.0, 0.5, 0.0).normalized());
  v.push_back(std::move(o));
  return hc::make_scene("ball and plate", std::move(v));
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}
bool same_bits(const Vector3d& a, const Vector3d& b) {
  return std::memcmp(a.data(), b.data(), 3 * sizeof(double)) == 0;
}
bool same_bits(const hc::Contact& a, const hc::Contact& b) {
  return same_bits(a.point_m, b.point_m) && same_bits(a.normal, b.normal) &&
         same_bits(a.depth_m, b.depth_m) && a.object == b.object && a.segment == b.segment;
}

/// "" when the two hands' states are the same bit for bit, else what differs.
std::string difference(const hc::TouchWorld& a, const hc::TouchWorld& b) {
  std::ostringstream out;
  for (std::size_t f = 0; f < hc::kFingers; ++f) {
    const hc::ProxyState& x = a.proxies()[f];
    const hc::ProxyState& y = b.proxies()[f];
    if (!same_bits(x.proxy_m, y.proxy_m) || !same_bits(x.tracked_m, y.tracked_m) ||
        !same_bits(x.radius_m, y.radius_m) || x.in_contact != y.in_contact ||
        x.planes != y.planes || (x.in_contact && !same_bits(x.contact, y.contact)) ||
        !same_bits(x.stiffness_n_per_m, y.stiffness_n_per_m) ||
        !same_bits(x.damping_n_s_per_m, y.damping_n_s_per_m)) {
      out << "proxy " << f << ": " << x.proxy_m.transpose() << " vs " << y.proxy_m.transpose()
          << "; ";
    }
    const hc::ProxyCacheStats p = a.cache_stats(f);
    const hc::ProxyCacheStats q = b.cache_stats(f);
    if (p.refills != q.refills || p.cached_sweeps != q.cached_sweeps ||
        p.uncached_sweeps != q.uncached_sweeps || p.candidates != q.candidates ||
        p.valid != q.valid) {
      out << "proxy cache " << f << ": " << p.refills << " vs " << q.refills << " refills; ";
    }
  }
  for (std::size_t k = 0; k < hc::kPhalanges; ++k) {
    const hc::ProxyCacheStats p = a.phalanx_cache_stats(k);
    const hc::ProxyCacheStats q = b.phalanx_cache_stats(k);
    if (p.refills != q.refills || p.cached_sweeps != q.cached_sweeps ||
        p.uncached_sweeps != q.uncached_sweeps || p.candidates != q.candidates ||
        p.valid != q.valid) {
      out << "phalanx cache " << k << "; ";
    }
  }
  const hc::ContactSet& ca = a.contacts();
  const hc::ContactSet& cb = b.contacts();
  if (ca.count != cb.count) {
    out << int{ca.count} << " vs " << int{cb.count} << " contacts; ";
  } else {
    for (std::size_t j = 0; j < ca.count; ++j) {
      if (!same_bits(ca.items[j], cb.items[j])) out << "contact " << j << "; ";
    }
  }
  return out.str();
}

/// A whole hand's input on a random walk drawn toward `centre` (inside the objects), now and then
/// a jump: 5 fingertip spheres and 15 capsules, each moving on its own.
struct RandomHand {
  RandomHand(std::uint32_t seed, const Vector3d& centre) : rng(seed), centre_m(centre) {
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      in.fingertips_m[f] = centre_m + 0.09 * vec().normalized();
      in.fingertip_radius_m[f] = 0.006 + 0.004 * unit();
    }
    for (std::size_t k = 0; k < hc::kPhalanges; ++k) {
      in.phalanges[k].a_m = centre_m + 0.09 * vec().normalized();
      in.phalanges[k].radius_m = 0.005 + 0.005 * unit();
      dir[k] = vec().normalized();
      len[k] = 0.015 + 0.035 * unit();
    }
  }
  double unit() { return pos(rng); }
  Vector3d vec() { return Vector3d(sym(rng), sym(rng), sym(rng)); }
  double scale() { return unit() < 0.05 ? 0.05 : (unit() < 0.5 ? 0.003 : 0.0003); }
  const hc::HandInput& step() {
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      Vector3d& p = in.fingertips_m[f];
      p += scale() * vec() - 0.03 * (p - centre_m);
    }
    for (std::size_t k = 0; k < hc::kPhalanges; ++k) {
      hc::SegmentCapsule& c = in.phalanges[k];
      c.a_m += scale() * vec() - 0.03 * (c.a_m - centre_m);
      dir[k] = (dir[k] + 0.05 * vec()).normalized();
      c.b_m = c.a_m + len[k] * dir[k];
    }
    return in;
  }

  std::mt19937 rng;
  std::uniform_real_distribution<double> sym{-1.0, 1.0};
  std::uniform_real_distribution<double> pos{0.0, 1.0};
  Vector3d centre_m;
  hc::HandInput in;
  std::array<Vector3d, hc::kPhalanges> dir{};
  std::array<double, hc::kPhalanges> len{};
};

/// `p` reflected across the plane x = 0.
Vector3d mirror(const Vector3d& p) {
  return {-p.x(), p.y(), p.z()};
}

}  // namespace

// A right hand and its mirrored left (hand_model's geometry, HandGeometry::mirrored) lowered onto
// one plate, mirror images of each other, each tick updating both: each hand's proxies and
// contacts are its own (under its own fingertips, on its side), and the left's are the right's
// mirrored, as the scene is symmetric.
TEST(TouchTwoHands, BothHandsTouchTheSameObjectInOneTick) {
  std::vector<hc::SceneObject> v;
  v.push_back(hc::test::object("plate", hc::test::square(0.5), 600.0));
  const std::shared_ptr<const hc::TouchScene> scene =
      hc::TouchScene::build(hc::make_scene("plate", std::move(v)));
  hc::TouchWorld right(scene);
  hc::TouchWorld left(scene);

  const hh::HandGeometry g_right = hh::HandGeometry::from_hand_size(0.19, 0.085);
  const hh::HandGeometry g_left = g_right.mirrored();
  ASSERT_EQ(g_left.side, hapticd::hand::Side::kLeft);
  hh::JointAngles joints{};  // some flexion: not a flat hand
  joints[static_cast<std::size_t>(hh::Joint::kIndexPipFlexion)] = 0.4;
  joints[static_cast<std::size_t>(hh::Joint::kThumbIndexAbduction)] = 0.3;
  // Pitched: no phalanx lies parallel to the plate, so each has one deepest point (a tie between
  // two equally deep ends would be broken by the triangles' order, which mirroring changes).
  const Eigen::Matrix3d pitch = Eigen::AngleAxisd(0.2, Vector3d::UnitX()).toRotationMatrix();
  Eigen::Isometry3d wrist_r = Eigen::Isometry3d::Identity();
  wrist_r.linear() = pitch;
  hh::HandPose pose_r, pose_l;
  hc::HandInput in_r, in_l;
  auto pose = [&](double z) {
    wrist_r.translation() = Vector3d(0.15, 0.0, z);
    Eigen::Isometry3d wrist_l = Eigen::Isometry3d::Identity();
    wrist_l.linear() = pitch;  // a turn about x is its own mirror image
    wrist_l.translation() = mirror(wrist_r.translation());
    ASSERT_TRUE(hh::forward_kinematics(g_right, joints, wrist_r, pose_r));
    ASSERT_TRUE(hh::forward_kinematics(g_left, joints, wrist_l, pose_l));
    hc::hand_input_from_pose(pose_r, in_r);
    hc::hand_input_from_pose(pose_l, in_l);
  };
  pose(0.3);
  for (std::size_t f = 0; f < hc::kFingers; ++f) {
    // The hands are apart (and each other's mirror image).
    ASSERT_GT(in_r.fingertips_m[f].x(), 0.02) << f;
    ASSERT_LT((mirror(in_r.fingertips_m[f]) - in_l.fingertips_m[f]).norm(), 1e-12) << f;
  }
  right.reset(in_r);
  left.reset(in_l);
  int both_touching = 0;
  hapticd::test::ThreadAllocationScope allocations;
  for (int i = 0; i < 600; ++i) {
    pose(0.3 - 0.001 * i);  // down through the plate: the wrists end 30 cm below it
    ASSERT_NE(right.update(in_r), hc::TouchStatus::kBadInput);
    ASSERT_NE(left.update(in_l), hc::TouchStatus::kBadInput);
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      const hc::ProxyState& r = right.proxies()[f];
      const hc::ProxyState& l = left.proxies()[f];
      ASSERT_TRUE(r.tracked_m.isApprox(in_r.fingertips_m[f])) << i;
      ASSERT_TRUE(l.tracked_m.isApprox(in_l.fingertips_m[f])) << i;
      ASSERT_GE(r.proxy_m.z(), in_r.fingertip_radius_m[f] - 1e-9) << i << " " << f;
      ASSERT_GE(l.proxy_m.z(), in_l.fingertip_radius_m[f] - 1e-9) << i << " " << f;
      ASSERT_EQ(r.in_contact, l.in_contact) << i << " " << f;
      ASSERT_LT((mirror(r.proxy_m) - l.proxy_m).norm(), 1e-9) << i << " " << f;
    }
    const hc::ContactSet& cr = right.contacts();
    const hc::ContactSet& cl = left.contacts();
    ASSERT_EQ(cr.count, cl.count) << i;
    for (std::size_t j = 0; j < cr.count; ++j) {
      const hc::Contact& a = cr.items[j];
      const hc::Contact& b = cl.items[j];
      ASSERT_EQ(a.segment, b.segment);
      ASSERT_EQ(a.object, 0);
      ASSERT_EQ(b.object, 0);
      ASSERT_GT(a.point_m.x(), 0.0) << i;  // the right hand's contacts on its side
      ASSERT_LT(b.point_m.x(), 0.0) << i;  // the left's on its own
      ASSERT_LT((mirror(a.point_m) - b.point_m).norm(), 1e-9) << i << " " << j;
      ASSERT_NEAR(a.depth_m, b.depth_m, 1e-9);
      if (a.segment >= hc::kFingertipSegment0) {  // under that hand's own fingertip
        const std::size_t f = a.segment - hc::kFingertipSegment0;
        EXPECT_LT((a.point_m - in_r.fingertips_m[f]).head<2>().norm(), 1e-9);
        EXPECT_LT((b.point_m - in_l.fingertips_m[f]).head<2>().norm(), 1e-9);
      }
    }
    int touching = 0;
    for (std::size_t f = 0; f < hc::kFingers; ++f)
      touching += right.proxies()[f].in_contact && left.proxies()[f].in_contact ? 1 : 0;
    both_touching += touching == 5 ? 1 : 0;
  }
  EXPECT_EQ(allocations.count(), 0u);  // two hands' ticks allocate nothing either
  EXPECT_GT(both_touching, 50);        // every fingertip of both hands on the plate, same ticks
  EXPECT_GE(right.contacts().count, 5);
  EXPECT_GE(left.contacts().count, 5);
}

// The shared scene is built once: the worlds hold the same TouchScene, building a hand's world on
// it copies nothing of it (one allocation, its own state), and it outlives whoever built it.
TEST(TouchTwoHands, TheSceneIsBuiltOnceAndShared) {
  const hc::Scene base = ball_and_plate();
  std::shared_ptr<const hc::TouchScene> scene;
  std::uint64_t build_allocations = 0;
  {
    hapticd::test::ThreadAllocationScope a;
    scene = hc::TouchScene::build(base);
    build_allocations = a.count();
  }
  std::uint64_t hand_allocations = 0;
  std::unique_ptr<hc::TouchWorld> right;
  {
    hapticd::test::ThreadAllocationScope a;
    right = std::make_unique<hc::TouchWorld>(scene);
    hand_allocations = a.count();
  }
  hc::TouchWorld left(scene);
  EXPECT_EQ(right->scene().get(), scene.get());
  EXPECT_EQ(left.scene().get(), scene.get());
  EXPECT_EQ(scene.use_count(), 3);
  EXPECT_LE(hand_allocations, 2u);    // the world and its state: nothing of the scene
  EXPECT_GT(build_allocations, 10u);  // what building the scene takes, for comparison
  EXPECT_EQ(scene->object_count(), 2u);
  EXPECT_EQ(scene->object_name(1), "plate");
  EXPECT_EQ(left.object_name(1), "plate");
  EXPECT_THROW((void)scene->object_name(2), std::out_of_range);
  std::size_t triangles = 0;
  for (const auto& o : base.objects)
    triangles += o.mesh.triangles.size();
  EXPECT_EQ(scene->triangle_count(), triangles);
  // At least the query data: per triangle its vertices, normal and bounding sphere (20 doubles).
  EXPECT_GT(scene->memory_bytes(), triangles * 20 * sizeof(double));
  // Each hand's own state: at least the 20 caches' candidate slots.
  EXPECT_GT(hc::TouchWorld::hand_state_bytes(), (hc::kFingers + hc::kPhalanges) * 1024 * 32);
  // A world with a scene of its own (the one-hand constructor) builds another.
  const hc::TouchWorld solo(base);
  EXPECT_NE(solo.scene().get(), scene.get());
  EXPECT_EQ(solo.scene().use_count(), 1);

  // The builder lets go: the hands keep the scene and go on touching it.
  scene.reset();
  RandomHand hand(3, Vector3d::Zero());
  int contacts = 0;
  for (int i = 0; i < 200; ++i) {
    (void)right->update(hand.step());
    contacts += right->contacts().count;
  }
  EXPECT_GT(contacts, 100);
  EXPECT_EQ(left.scene().use_count(), 2);
  right.reset();
  EXPECT_EQ(left.scene().use_count(), 1);
  (void)left.update(hand.step());

  const std::shared_ptr<const hc::TouchScene> none;
  EXPECT_THROW(hc::TouchWorld{none}, hc::SceneError);
  hc::TouchConfig bad;
  bad.max_sweeps = 0;
  EXPECT_THROW(hc::TouchWorld(left.scene(), bad), hc::SceneError);
  EXPECT_THROW((void)hc::TouchScene::build(hc::Scene{}), hc::SceneError);
}

// The right hand on a shared scene, with the left hand moving through the same objects between
// its ticks (and being reset), is bit for bit a one-hand world with a scene of its own given the
// right hand's inputs: proxies, contacts, statuses and cache counters at every tick.
TEST(TouchTwoHands, EachHandIsBitIdenticalToAOneHandWorld) {
  const hc::Scene base = ball_and_plate();
  const auto scene = hc::TouchScene::build(base);
  for (const bool cache : {true, false}) {
    SCOPED_TRACE(cache ? "with caches" : "without caches");
    hc::TouchConfig config;
    config.candidate_cache = cache;
    hc::TouchWorld solo(base, config);
    hc::TouchWorld right(scene, config);
    hc::TouchWorld left(scene, config);
    RandomHand hand_r(101, Vector3d(0.0, 0.0, 0.0));
    RandomHand hand_l(202, Vector3d(0.01, -0.01, 0.0));
    solo.reset(hand_r.in);
    right.reset(hand_r.in);
    left.reset(hand_l.in);
    int contacts = 0;
    int left_contacts = 0;
    for (int i = 0; i < 1000; ++i) {
      const hc::HandInput& in = hand_r.step();
      if (i % 2 == 0) (void)left.update(hand_l.step());  // before the right hand's tick
      const hc::TouchStatus a = solo.update(in);
      const hc::TouchStatus b = right.update(in);
      (void)left.update(hand_l.step());  // and after it
      if (i == 500) left.reset(hand_l.in);
      ASSERT_EQ(a, b) << "tick " << i;
      const std::string d = difference(solo, right);
      ASSERT_TRUE(d.empty()) << "tick " << i << ": " << d;
      contacts += right.contacts().count;
      left_contacts += left.contacts().count;
    }
    EXPECT_GT(contacts, 2000);  // the hands did touch, both of them
    EXPECT_GT(left_contacts, 2000);
    // The left hand's own caches were busy too (they are not the right's).
    if (cache) {
      EXPECT_GT(left.cache_stats(0).refills, 0u);
    }
  }
}

// Nothing the left hand does (ticks, a fingertip alone, reset, reseat) changes the right hand's
// proxies, contacts or caches.
TEST(TouchTwoHands, OneHandsCallsLeaveTheOtherHandAlone) {
  const auto scene = hc::TouchScene::build(ball_and_plate());
  hc::TouchWorld right(scene);
  hc::TouchWorld left(scene);
  hc::TouchWorld right_copy(scene);  // the right hand's twin, which only ever sees its inputs
  RandomHand hand_r(7, Vector3d::Zero());
  RandomHand hand_l(8, Vector3d::Zero());
  right.reset(hand_r.in);
  right_copy.reset(hand_r.in);
  for (int i = 0; i < 300; ++i) {
    const hc::HandInput& in = hand_r.step();
    (void)right.update(in);
    (void)right_copy.update(in);
  }
  ASSERT_GT(right.contacts().count, 0);
  left.reset(hand_l.in);
  for (int i = 0; i < 300; ++i) {
    (void)left.update(hand_l.step());
    (void)left.update_fingertip(i % hc::kFingers, hand_l.in.fingertips_m[0], 0.008);
    if (i == 100) left.reset(hand_l.in);
    if (i == 200) (void)left.reseat(right.proxies(), Eigen::Affine3d::Identity());
    ASSERT_TRUE(difference(right, right_copy).empty()) << "left call " << i;
  }
  EXPECT_GT(left.cache_stats(1).refills, 0u);
  // And the right hand goes on as its twin does.
  for (int i = 0; i < 100; ++i) {
    const hc::HandInput& in = hand_r.step();
    ASSERT_EQ(right.update(in), right_copy.update(in));
    ASSERT_TRUE(difference(right, right_copy).empty()) << "tick " << i;
  }
}

// A scale switch with two hands touching: one TouchScene built for the new view, both hands'
// worlds on it, each re-seated from its own old world; each hand the same, bit for bit, as a
// one-hand world doing the same switch.
TEST(TouchTwoHands, AViewSwitchBuildsOneSceneForBothHands) {
  const hc::Scene base = ball_and_plate();
  const hc::SceneView view;
  const hc::SceneView next = hc::rescaled(view, 1.6, Vector3d(0.0, 0.0, 0.04));
  const auto before = hc::TouchScene::build(hc::scene_at(base, view));
  hc::TouchWorld right(before);
  hc::TouchWorld left(before);
  hc::TouchWorld solo_r(hc::scene_at(base, view));
  hc::TouchWorld solo_l(hc::scene_at(base, view));
  RandomHand hand_r(31, Vector3d::Zero());
  RandomHand hand_l(32, Vector3d::Zero());
  right.reset(hand_r.in);
  solo_r.reset(hand_r.in);
  left.reset(hand_l.in);
  solo_l.reset(hand_l.in);
  for (int i = 0; i < 200; ++i) {
    (void)right.update(hand_r.step());
    (void)solo_r.update(hand_r.in);
    (void)left.update(hand_l.step());
    (void)solo_l.update(hand_l.in);
  }
  const hc::Scene shown = hc::scene_at(base, next);
  const auto after = hc::TouchScene::build(shown);
  hc::TouchWorld right2(after);
  hc::TouchWorld left2(after);
  hc::TouchWorld solo_r2(shown);
  hc::TouchWorld solo_l2(shown);
  const Eigen::Affine3d change = hc::view_change(view, next);
  const std::size_t moved_r = right2.reseat(right.proxies(), change);
  const std::size_t moved_l = left2.reseat(left.proxies(), change);
  EXPECT_EQ(moved_r, solo_r2.reseat(solo_r.proxies(), change));
  EXPECT_EQ(moved_l, solo_l2.reseat(solo_l.proxies(), change));
  EXPECT_EQ(right2.scene().get(), after.get());
  EXPECT_EQ(left2.scene().get(), after.get());
  EXPECT_EQ(after.use_count(), 3);
  EXPECT_TRUE(difference(right2, solo_r2).empty()) << difference(right2, solo_r2);
  EXPECT_TRUE(difference(left2, solo_l2).empty()) << difference(left2, solo_l2);
  int in_contact = 0;
  for (int i = 0; i < 100; ++i) {
    (void)right2.update(hand_r.step());
    (void)solo_r2.update(hand_r.in);
    (void)left2.update(hand_l.step());
    (void)solo_l2.update(hand_l.in);
    ASSERT_TRUE(difference(right2, solo_r2).empty()) << i;
    ASSERT_TRUE(difference(left2, solo_l2).empty()) << i;
    in_contact += right2.contacts().count + left2.contacts().count;
  }
  EXPECT_GT(in_contact, 100);
}
