// The VHT stand-in's library (vht.hpp, control.hpp): the SDK's calls as the spec states them,
// each recorded, with the faults the tests ask for.
#include <cstdio>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "vht_standin/control.hpp"
#include "vht_standin/vht.hpp"

namespace {

struct State {
  std::mutex mu;
  std::vector<std::string> calls;
  vht_standin::Fault fault = vht_standin::Fault::kNone;
  int mode = GR_CONTROL_DEFAULT;
  int live = 0;
  double clock = 0.0;  ///< the unit's update time, seconds (advances 1 ms per update)
};

State& state() {
  static State s;
  return s;
}

void record(const std::string& what) {
  State& s = state();
  std::lock_guard lk(s.mu);
  s.calls.push_back(what);
}

vht_standin::Fault fault() {
  State& s = state();
  std::lock_guard lk(s.mu);
  return s.fault;
}

vhtIOConn kGrasp("grasp", "localhost", "12345", "RightGrasp", "1000");
vhtIOConn kGlove("glove", "localhost", "12345", "RightGlove", "100");

}  // namespace

namespace vht_standin {

void reset() {
  State& s = state();
  std::lock_guard lk(s.mu);
  s.calls.clear();
  s.fault = Fault::kNone;
  s.mode = GR_CONTROL_DEFAULT;
}

void set_fault(Fault f) {
  State& s = state();
  std::lock_guard lk(s.mu);
  s.fault = f;
  if (f == Fault::kModeChanged) s.mode = GR_CONTROL_IDLE;
  if (f == Fault::kUnitReset) s.mode = GR_CONTROL_RESET;
}

std::vector<std::string> calls() {
  State& s = state();
  std::lock_guard lk(s.mu);
  return s.calls;
}

int live_grasps() {
  State& s = state();
  std::lock_guard lk(s.mu);
  return s.live;
}

int mode() {
  State& s = state();
  std::lock_guard lk(s.mu);
  return s.mode;
}

}  // namespace vht_standin

vhtIOConn::vhtIOConn(const char* /*deviceClass*/, const char* /*host*/, const char* /*port*/,
                     const char* device, const char* /*rate*/) {
  std::snprintf(name_, sizeof name_, "%s", device != nullptr ? device : "");
}

vhtIOConn* vhtIOConn::getDefault(const char* name) {
  const std::string n = name != nullptr ? name : "";
  record("getDefault " + n);
  if (n == kGrasp.name()) return &kGrasp;
  if (n == kGlove.name()) return &kGlove;
  return nullptr;
}

vhtDevice::~vhtDevice() = default;
int vhtDevice::connect() {
  connected_ = true;
  return 0;
}
int vhtDevice::disconnect() {
  connected_ = false;
  return 0;
}
int vhtDevice::update() {
  return 0;
}
double vhtDevice::getLastUpdateTime() {
  return last_update_;
}

vhtCyberGrasp::vhtCyberGrasp(vhtIOConn* grasp, vhtIOConn* glove, bool doConnect) {
  record(std::string("vhtCyberGrasp(") + (grasp != nullptr ? grasp->name() : "null") + ", " +
         (glove != nullptr ? glove->name() : "null") + ", doConnect=" + (doConnect ? "1" : "0") +
         ")");
  {
    State& s = state();
    std::lock_guard lk(s.mu);
    ++s.live;
  }
  if (doConnect) (void)connect();
}

vhtCyberGrasp::~vhtCyberGrasp() {
  record("~vhtCyberGrasp");
  State& s = state();
  std::lock_guard lk(s.mu);
  --s.live;
}

int vhtCyberGrasp::connect() {
  record("connect");
  const auto f = fault();
  // A lost link stays lost: connecting again fails while it lasts.
  if (f == vht_standin::Fault::kConnectFails || f == vht_standin::Fault::kConnectionLost) return -1;
  connected_ = true;
  return 0;
}

int vhtCyberGrasp::disconnect() {
  record("disconnect");
  connected_ = false;
  return 0;
}

int vhtCyberGrasp::update() {
  record("update");
  const auto f = fault();
  if (f == vht_standin::Fault::kThrows) throw std::runtime_error("stand-in: Device Manager gone");
  if (!connected_) return -1;
  if (f != vht_standin::Fault::kConnectionLost) {
    State& s = state();
    std::lock_guard lk(s.mu);
    s.clock += 0.001;
    last_update_ = s.clock;
  }
  return 0;
}

double vhtCyberGrasp::getLastUpdateTime() {
  record("getLastUpdateTime");
  return last_update_;
}

int vhtCyberGrasp::setForce(double f[5]) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "setForce %.3f %.3f %.3f %.3f %.3f", f[0], f[1], f[2], f[3], f[4]);
  record(buf);
  if (fault() == vht_standin::Fault::kErrorCode) return -1;
  if (!connected_) return -1;
  State& s = state();
  std::lock_guard lk(s.mu);
  // Another client holding the unit (or the unit in its reset) keeps its mode while it lasts.
  if (s.fault != vht_standin::Fault::kModeChanged && s.fault != vht_standin::Fault::kUnitReset)
    s.mode = GR_CONTROL_FORCE;
  return 0;
}

void vhtCyberGrasp::setMode(int mode) {
  record("setMode " + std::to_string(mode));
  State& s = state();
  std::lock_guard lk(s.mu);
  if (s.fault != vht_standin::Fault::kModeChanged && s.fault != vht_standin::Fault::kUnitReset)
    s.mode = mode;
}

int vhtCyberGrasp::getMode() {
  record("getMode");
  State& s = state();
  std::lock_guard lk(s.mu);
  return s.mode;
}
