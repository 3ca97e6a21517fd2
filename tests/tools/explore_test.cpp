// hapticd-explore analyse on scripted sessions with known touches: bags written with BagWriter
// whose /hapticd/contacts messages stroke known lines across one face of a box, against the
// coverage computed analytically from the strokes; and every kind of bad input.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <vector>

#include "hapticd/daemon/bag/topics.hpp"
#include "hapticd/daemon/bag/writer.hpp"
#include "hapticd/force_control/guidance.hpp"
#include "run_tool.hpp"
#include "test_files.hpp"

namespace {

namespace bag = hapticd::daemon::bag;
using hapticd::daemon::dds::test::run_tool;
using hapticd::daemon::dds::test::ToolResult;

constexpr double kR = 0.008;  // the contact radius the tool uses by default

struct Tip {
  bool in_contact = false;
  double p[3] = {0, 0, 0};
  double n[3] = {0, 0, 0};
  std::int32_t object = -1;
};

/// A hapticd/msg/Contacts sample as XCDR1 little-endian, laid out from
/// daemon/dds/idl/hapticd_msgs.idl by hand: three uint64, then five FingerContact of 136 bytes
/// (boolean at 0; proxy, tracked, point, normal Vector3 at 8, 32, 56, 80; depth at 104; int32
/// object_index at 112; uint8 segment at 116; stiffness, damping at 120, 128).
std::vector<std::uint8_t> contacts_cdr(std::uint64_t seq, std::uint64_t t_ns,
                                       const std::array<Tip, 5>& tips) {
  std::vector<std::uint8_t> b(4 + 24 + 5 * 136, 0);
  b[1] = 0x01;
  auto put = [&](std::size_t off, const void* v, std::size_t n) { std::memcpy(&b[4 + off], v, n); };
  put(0, &seq, 8);
  put(8, &t_ns, 8);
  put(16, &t_ns, 8);
  for (std::size_t f = 0; f < 5; ++f) {
    const std::size_t base = 24 + 136 * f;
    b[4 + base] = tips[f].in_contact ? 1 : 0;
    put(base + 8, tips[f].p, 24);   // proxy
    put(base + 32, tips[f].p, 24);  // tracked
    put(base + 56, tips[f].p, 24);  // point
    put(base + 80, tips[f].n, 24);
    put(base + 112, &tips[f].object, 4);
    const double k = 600;
    put(base + 120, &k, 8);
  }
  return b;
}

/// The box: 100 x 80 x 60 mm about its origin (an OBJ in millimetres, 12 triangles, a vertex list
/// per face as exporters write them), placed at (0.2, 0.1, 0.03) m: its top face is at z = 0.06 m,
/// x in [0.15, 0.25], y in [0.06, 0.14]. A second box, never touched, beside it.
std::filesystem::path write_scene(const std::filesystem::path& dir) {
  std::ofstream obj(dir / "box.obj");
  const double hx = 50, hy = 40, hz = 30;
  int v = 0;
  auto quad = [&](std::array<std::array<double, 3>, 4> q) {
    for (const auto& p : q)
      obj << "v " << p[0] << ' ' << p[1] << ' ' << p[2] << '\n';
    obj << "f " << v + 1 << ' ' << v + 2 << ' ' << v + 3 << '\n';
    obj << "f " << v + 1 << ' ' << v + 3 << ' ' << v + 4 << '\n';
    v += 4;
  };
  quad({{{-hx, -hy, hz}, {hx, -hy, hz}, {hx, hy, hz}, {-hx, hy, hz}}});      // top, +z
  quad({{{-hx, -hy, -hz}, {-hx, hy, -hz}, {hx, hy, -hz}, {hx, -hy, -hz}}});  // bottom
  quad({{{hx, -hy, -hz}, {hx, hy, -hz}, {hx, hy, hz}, {hx, -hy, hz}}});      // +x
  quad({{{-hx, -hy, -hz}, {-hx, -hy, hz}, {-hx, hy, hz}, {-hx, hy, -hz}}});  // -x
  quad({{{-hx, hy, -hz}, {-hx, hy, hz}, {hx, hy, hz}, {hx, hy, -hz}}});      // +y
  quad({{{-hx, -hy, -hz}, {hx, -hy, -hz}, {hx, -hy, hz}, {-hx, -hy, hz}}});  // -y
  obj.close();
  const auto scene = dir / "boxes.ini";
  std::ofstream(scene) << "[scene]\nname = boxes\n\n[object.box]\nmesh = box.obj\nunits = mm\n"
                          "position_m = 0.2 0.1 0.03\nstiffness_n_per_m = 600\n\n"
                          "[object.other]\nmesh = box.obj\nunits = mm\n"
                          "position_m = 0.5 0.1 0.03\nstiffness_n_per_m = 600\n";
  return scene;
}

/// A stroke of one fingertip on the box's top face: at 1 kHz from (x, y0) to (x, y1), 50 mm/s.
struct Stroke {
  std::size_t finger;
  double x, y0, y1;
};

constexpr double kTopZ = 0.06;
constexpr double kEdgeX = 0.25;  // the top face's +x edge

/// Writes the session: 100 ms untouched, each stroke, 200 ms lifted after each. Returns the
/// number of messages in contact.
std::size_t write_session(const std::filesystem::path& dir, const std::vector<Stroke>& strokes) {
  bag::BagWriter w(dir, {bag::find_topic("contacts")}, {});
  std::uint64_t seq = 1000;
  std::uint64_t t = 1'700'000'000'000'000'000ULL;
  std::size_t touching = 0;
  auto emit = [&](const std::array<Tip, 5>& tips) {
    const auto cdr = contacts_cdr(seq++, t, tips);
    EXPECT_TRUE(w.write(0, static_cast<std::int64_t>(t), cdr)) << w.error();
    t += 1'000'000;
  };
  for (int i = 0; i < 100; ++i)
    emit({});
  for (const Stroke& s : strokes) {
    const int steps = static_cast<int>(std::lround(std::abs(s.y1 - s.y0) / 0.00005));
    for (int i = 0; i <= steps; ++i) {
      std::array<Tip, 5> tips{};
      Tip& tip = tips[s.finger];
      tip.in_contact = true;
      tip.p[0] = s.x;
      tip.p[1] = s.y0 + (s.y1 - s.y0) * i / steps;
      tip.p[2] = kTopZ;
      tip.n[2] = 1.0;
      tip.object = 0;
      emit(tips);
      ++touching;
    }
    for (int i = 0; i < 200; ++i)
      emit({});
  }
  w.close();
  return touching;
}

/// The area within kR of a segment of length L on the face, at distance d (< kR) from a straight
/// edge it runs parallel to (the caps inside the face): the stadium L x 2r plus a disc, less the
/// strip beyond the edge (L x (r - d)) and the disc's segment beyond it.
double stadium_at_edge_m2(double length, double d) {
  const double r = kR;
  const double segment = r * r * std::acos(d / r) - d * std::sqrt(r * r - d * d);
  return length * (r + d) + std::numbers::pi * r * r - segment;
}
double stadium_m2(double length) {
  return length * 2 * kR + std::numbers::pi * kR * kR;
}

ToolResult analyse(const std::vector<std::string>& args) {
  std::vector<std::string> all{"analyse"};
  all.insert(all.end(), args.begin(), args.end());
  return run_tool("hapticd-explore", all, std::chrono::seconds(120));
}

TEST(Explore, AStrokeAcrossOneFaceOfABoxIsItsCoverageAndNoOtherFacesIsTouched) {
  const auto dir = hapticd::test::fresh_test_dir("hapticd_explore");
  const auto scene = write_scene(dir);
  // One stroke 3 mm from the +x edge (its band is cut by the edge, and the +x side face lies
  // within the radius of it but faces another way), one in the middle of the face.
  const std::vector<Stroke> strokes{{1, kEdgeX - 0.003, 0.075, 0.125}, {2, 0.18, 0.08, 0.11}};
  const std::size_t touching = write_session(dir / "bag", strokes);
  const double truth = stadium_at_edge_m2(0.050, 0.003) + stadium_m2(0.030);
  const double top_area = 0.1 * 0.08;

  const auto r = analyse({(dir / "bag").string(), "--scene", scene.string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["objects"].size(), 2u) << r.out;
  const auto& box = j["objects"][0];
  EXPECT_EQ(box["name"], "box");
  ASSERT_EQ(box["faces"].size(), 6u) << "a box has six faces: " << box.dump();
  int tops = 0;
  for (const auto& f : box["faces"]) {
    EXPECT_EQ(f["triangles"], 2);
    if (std::abs(f["normal"][2].get<double>()) > 0.99 && f["centre_m"][2].get<double>() > 0.05) {
      ++tops;
      EXPECT_NEAR(f["area_m2"].get<double>(), top_area, 1e-9);
      const double got = f["covered_m2"].get<double>();
      EXPECT_NEAR(got / truth, 1.0, 0.02) << "covered " << got << " m2, truth " << truth;
      EXPECT_NEAR(f["coverage"].get<double>(), truth / top_area, 0.02 * truth / top_area);
    } else {
      EXPECT_EQ(f["covered_m2"].get<double>(), 0.0) << "a face never touched: " << f.dump();
    }
  }
  EXPECT_EQ(tops, 1);
  EXPECT_NEAR(box["coverage"].get<double>(), truth / (2 * (0.1 * 0.08 + 0.1 * 0.06 + 0.08 * 0.06)),
              0.02 * truth / 0.0376);
  EXPECT_EQ(box["contact_points"], touching);
  EXPECT_NEAR(box["contact_time_s"].get<double>(), touching * 0.001, 1e-6);
  EXPECT_NEAR(box["first_touch_s"].get<double>(), 0.100, 1e-9);
  const auto& other = j["objects"][1];
  EXPECT_EQ(other["covered_m2"].get<double>(), 0.0);
  ASSERT_TRUE(other.contains("first_touch_s"));
  EXPECT_TRUE(other["first_touch_s"].is_null());
  EXPECT_EQ(other["contact_time_s"].get<double>(), 0.0);

  // The text form says the same.
  const auto text = analyse({(dir / "bag").string(), "--scene", scene.string()});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("object box: coverage"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("object other: coverage 0.00 %"), std::string::npos) << text.out;
}

void sql(const std::filesystem::path& db, const std::string& statement) {
  sqlite3* d = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &d), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(d, statement.c_str(), nullptr, nullptr, &err), SQLITE_OK)
      << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(d);
}

void expect_error(const ToolResult& r, const std::string& what) {
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.err.find(what), std::string::npos) << "expected '" << what << "' in: " << r.err;
  EXPECT_EQ(r.out, "");
}

TEST(Explore, BadBagsAndScenesAreClearErrorsNamingThem) {
  const auto dir = hapticd::test::fresh_test_dir("hapticd_explore");
  const auto scene = write_scene(dir);
  const std::string s = scene.string();
  write_session(dir / "good", {{1, 0.2, 0.08, 0.1}});
  const auto good_db = dir / "good" / "good_0.db3";

  expect_error(analyse({(dir / "nothing").string(), "--scene", s}),
               (dir / "nothing").string() + ": not a bag folder (does not exist)");
  expect_error(analyse({(dir / "good").string(), "--scene", (dir / "none.ini").string()}),
               (dir / "none.ini").string());
  {  // truncated: the first 1000 bytes of the database
    std::filesystem::create_directories(dir / "cut");
    const std::string all = hapticd::test::read_file(good_db);
    std::ofstream(dir / "cut" / "cut_0.db3", std::ios::binary) << all.substr(0, 1000);
    expect_error(analyse({(dir / "cut").string(), "--scene", s}),
                 (dir / "cut" / "cut_0.db3").string() + ": ");
  }
  {  // not a database at all
    std::filesystem::create_directories(dir / "text");
    std::ofstream(dir / "text" / "text_0.db3") << "metadata: not sqlite\n";
    expect_error(analyse({(dir / "text").string(), "--scene", s}),
                 (dir / "text" / "text_0.db3").string() + ": ");
  }
  {  // an empty folder
    std::filesystem::create_directories(dir / "empty");
    expect_error(analyse({(dir / "empty").string(), "--scene", s}), "no .db3 file");
  }
  {  // no contacts topic
    bag::BagWriter(dir / "nocontacts", {bag::find_topic("hand_state")}, {}).close();
    expect_error(analyse({(dir / "nocontacts").string(), "--scene", s}),
                 "no /hapticd/contacts topic (record it with hapticd-record --topics contacts)");
  }
  {  // the topic of another type
    std::filesystem::copy(dir / "good", dir / "typed");
    std::filesystem::rename(dir / "typed" / "good_0.db3", dir / "typed" / "typed_0.db3");
    sql(dir / "typed" / "typed_0.db3", "UPDATE topics SET type = 'hapticd/msg/HandState'");
    expect_error(analyse({(dir / "typed").string(), "--scene", s}),
                 "/hapticd/contacts is of type 'hapticd/msg/HandState' (cdr): expected "
                 "hapticd/msg/Contacts (cdr)");
  }
  {  // a message that is not a Contacts sample: too short, then too long
    std::filesystem::copy(dir / "good", dir / "short");
    const auto db = dir / "short" / "good_0.db3";
    sql(db, "UPDATE messages SET data = substr(data, 1, 300) WHERE id = 7");
    expect_error(analyse({(dir / "short").string(), "--scene", s}),
                 db.string() + ": message id 7: cdr: 300 bytes: ends inside a field");
    sql(db, "UPDATE messages SET data = zeroblob(2000) WHERE id = 7");
    expect_error(analyse({(dir / "short").string(), "--scene", s}),
                 db.string() + ": message id 7: cdr: encapsulation 0,0");
    sql(db,
        "UPDATE messages SET data = (SELECT data FROM messages WHERE id = 8) || zeroblob(64) "
        "WHERE id = 7");
    expect_error(analyse({(dir / "short").string(), "--scene", s}),
                 db.string() + ": message id 7: cdr: 64 bytes after the message");
  }
  {  // a contact on an object the scene does not have, a normal that is not one
    bag::BagWriter w(dir / "other-scene", {bag::find_topic("contacts")}, {});
    std::array<Tip, 5> tips{};
    tips[3].in_contact = true;
    tips[3].n[2] = 1;
    tips[3].object = 7;
    ASSERT_TRUE(w.write(0, 1, contacts_cdr(41, 1, tips)));
    w.close();
    expect_error(analyse({(dir / "other-scene").string(), "--scene", s}),
                 "contacts message id 1 (seq 41), finger 3: touches object 7, but the scene " + s +
                     " has 2 objects (was the session recorded with another scene?)");
    bag::BagWriter w2(dir / "bad-normal", {bag::find_topic("contacts")}, {});
    tips[3].object = 1;
    tips[3].n[2] = std::nan("");
    ASSERT_TRUE(w2.write(0, 1, contacts_cdr(42, 1, tips)));
    w2.close();
    expect_error(analyse({(dir / "bad-normal").string(), "--scene", s}),
                 "finger 3: contact normal (0.000000, 0.000000, nan) not a unit vector");
  }
  // Usage: no scene, no subcommand.
  EXPECT_EQ(analyse({(dir / "good").string()}).exit_code, 2);
  EXPECT_EQ(run_tool("hapticd-explore", {}).exit_code, 2);
}

// ---- hapticd-explore path ----------------------------------------------------------------------

/// The scripted index fingertip: a curve over and around an object, s in [0, 1] (0.32 m long).
Eigen::Vector3d scripted(double s) {
  return {0.1 * std::cos(std::numbers::pi * s), 0.3 + 0.05 * std::sin(2 * std::numbers::pi * s),
          0.15 + 0.1 * s};
}

/// A session of the index fingertip along scripted(s) for s in [s0, s1] at 1 kHz, about 5 cm/s,
/// with a tremor of up to 1.5 mm on each axis (7, 5 and 3 Hz) and the other fingers still.
void write_track(const std::filesystem::path& dir, double s0, double s1) {
  bag::BagWriter w(dir, {bag::find_topic("contacts")}, {});
  const int n = static_cast<int>(std::lround((s1 - s0) * 9000));
  std::uint64_t t = 1'700'000'000'000'000'000ULL;
  for (int i = 0; i <= n; ++i) {
    const double ts = i * 0.001;
    const Eigen::Vector3d p = scripted(s0 + (s1 - s0) * i / n) +
                              0.0015 * Eigen::Vector3d(std::sin(2 * std::numbers::pi * 7 * ts),
                                                       std::cos(2 * std::numbers::pi * 5 * ts),
                                                       std::sin(2 * std::numbers::pi * 3 * ts));
    std::array<Tip, 5> tips{};
    for (auto& tip : tips)
      tip.p[1] = 0.3;
    for (int k = 0; k < 3; ++k)
      tips[1].p[k] = p[k];
    EXPECT_TRUE(w.write(0, static_cast<std::int64_t>(t), contacts_cdr(1000 + i, t, tips)))
        << w.error();
    t += 1'000'000;
  }
  w.close();
}

ToolResult path_tool(const std::vector<std::string>& args) {
  std::vector<std::string> all{"path"};
  all.insert(all.end(), args.begin(), args.end());
  return run_tool("hapticd-explore", all, std::chrono::seconds(120));
}

/// The distance from `p` to the scripted curve (dense samples, 0.05 mm apart).
double from_scripted(const Eigen::Vector3d& p) {
  double best = 1e9;
  for (int k = 0; k <= 10000; ++k)
    best = std::min(best, (p - scripted(k / 10000.0)).norm());
  return best;
}

TEST(ExplorePath, TwoRecordedSessionsMakeAPathTheDaemonLoadsThatFollowsTheTrack) {
  const auto dir = hapticd::test::fresh_test_dir("hapticd_explore_path");
  // The tour recorded in two sessions, the second where the first stopped.
  write_track(dir / "first", 0.0, 0.55);
  write_track(dir / "second", 0.55, 1.0);
  const auto out = dir / "tour.csv";
  const auto r = path_tool({(dir / "first").string(), (dir / "second").string(), "--out",
                            out.string(), "--spacing-m", "0.01", "--smooth-m", "0.02"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(out.string() + ": "), std::string::npos) << r.out;
  // The daemon's loader takes it.
  const hapticd::force::GuidePath path = hapticd::force::load_guide_path(out.string());
  EXPECT_EQ(path.corridor_radius_m(), 0.02);
  // Points 1 cm apart along the track (0.32 m).
  double track_m = 0.0;
  for (int k = 1; k <= 10000; ++k)
    track_m += (scripted(k / 10000.0) - scripted((k - 1) / 10000.0)).norm();
  EXPECT_NEAR(path.length_m(), track_m, 0.01);
  EXPECT_NEAR(static_cast<double>(path.points_m().size()), track_m / 0.01 + 1.0, 2.0);
  for (const auto& s : path.segments())
    EXPECT_LT(s.length_m, 0.0151);
  // Within 2.2 mm (measured 1.7) of the scripted track everywhere (the tremor averaged out, the
  // curve's own bend shortened by the smoothing by under a millimetre) ...
  double worst = 0.0;
  for (const auto& p : path.points_m())
    worst = std::max(worst, from_scripted(p));
  EXPECT_LT(worst, 0.0022);
  // ... and the whole track within 2.2 mm of the path: nothing of it left out, ends included.
  double uncovered = 0.0;
  for (int k = 0; k <= 1000; ++k)
    uncovered = std::max(uncovered, path.nearest(scripted(k / 1000.0)).distance_m);
  EXPECT_LT(uncovered, 0.0022);
  std::printf("path: %zu points, %.3f m; farthest from the track %.2f mm, track from it %.2f mm\n",
              path.points_m().size(), path.length_m(), worst * 1e3, uncovered * 1e3);
  // The file says where it came from.
  const std::string text = hapticd::test::read_file(out);
  EXPECT_NE(text.find("# A guide path made by hapticd-explore path"), std::string::npos);
  EXPECT_NE(text.find((dir / "second").string()), std::string::npos);
}

TEST(ExplorePath, HostileBagsAreClearErrorsAndWriteNothing) {
  const auto dir = hapticd::test::fresh_test_dir("hapticd_explore_path_bad");
  write_track(dir / "good", 0.0, 0.3);
  const auto out = dir / "out.csv";
  const auto expect_refused = [&](const std::vector<std::string>& args, const std::string& what) {
    std::vector<std::string> all = args;
    all.insert(all.end(), {"--out", out.string()});
    const auto r = path_tool(all);
    EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
    EXPECT_NE(r.err.find(what), std::string::npos) << "expected '" << what << "' in: " << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << what;
  };
  expect_refused({(dir / "none").string()}, (dir / "none").string() + ": not a bag folder");
  expect_refused({(dir / "good").string(), (dir / "none").string()}, (dir / "none").string());
  {  // a fingertip that is not a number, and one that jumps 1 m (a bag of another session)
    std::filesystem::copy(dir / "good", dir / "nan");
    const auto db = dir / "nan" / "good_0.db3";
    // The index finger's proxy x: at 4 (header) + 24 + 136 + 8 bytes; a NaN's 8 bytes.
    sql(db,
        "UPDATE messages SET data = substr(data, 1, 172) || x'000000000000F87F' || "
        "substr(data, 181) WHERE id = 50");
    expect_refused({(dir / "nan").string()},
                   (dir / "nan").string() + ": message id 50 (seq 1049): fingertip at nan");
    std::filesystem::copy(dir / "good", dir / "jump");
    sql(dir / "jump" / "good_0.db3",
        "UPDATE messages SET data = substr(data, 1, 172) || x'000000000000F03F' || "
        "substr(data, 181) WHERE id = 50");
    expect_refused({(dir / "jump").string()},
                   (dir / "jump").string() + ": message id 50 (seq 1049): the fingertip jumps");
  }
  {  // a hand that never moves
    bag::BagWriter w(dir / "still", {bag::find_topic("contacts")}, {});
    std::array<Tip, 5> tips{};
    tips[1].p[1] = 0.3;
    for (int i = 0; i < 100; ++i)
      EXPECT_TRUE(w.write(0, i, contacts_cdr(i, static_cast<std::uint64_t>(i), tips)));
    w.close();
    expect_refused({(dir / "still").string()},
                   (dir / "still").string() + ": the fingertip never moved");
  }
  {  // a bag without contacts, a truncated database
    bag::BagWriter(dir / "nocontacts", {bag::find_topic("hand_state")}, {}).close();
    expect_refused({(dir / "nocontacts").string()}, "no /hapticd/contacts topic");
    std::filesystem::create_directories(dir / "cut");
    const std::string all = hapticd::test::read_file(dir / "good" / "good_0.db3");
    std::ofstream(dir / "cut" / "cut_0.db3", std::ios::binary) << all.substr(0, 1000);
    expect_refused({(dir / "cut").string()}, (dir / "cut" / "cut_0.db3").string() + ": ");
  }
  // An output folder that does not exist: named.
  const auto r = path_tool({(dir / "good").string(), "--out", (dir / "no" / "x.csv").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find((dir / "no" / "x.csv").string()), std::string::npos) << r.err;
  // Usage: no --out, a spacing out of range.
  EXPECT_EQ(path_tool({(dir / "good").string()}).exit_code, 2);
  EXPECT_EQ(
      path_tool({(dir / "good").string(), "--out", out.string(), "--spacing-m", "0"}).exit_code, 2);
}

}  // namespace
