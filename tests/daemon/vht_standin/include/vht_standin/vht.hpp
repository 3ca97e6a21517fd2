// A clean-room stand-in for the parts of the vendor's VirtualHand SDK ("VHT") that the `vht`
// force-device plug-in uses, written only from the facts of ../shared/spec/devices.md ("The vendor
// SDK"): the class and call names, the constructor arguments, the 0..1 finger commands and the
// control modes with their values. Nothing here comes from vendor files. Where the spec is silent
// (return types, argument constness, how a fault is reported) this stand-in makes the choice that
// lets the tests exercise every way the plug-in handles it: calls that return an int (negative:
// an error code), a call that throws, a mode changed behind the client's back, a connection that
// stops updating. The library records every call (control.hpp).
#pragma once

/// Control modes (the spec's names and values, GR_CONTROL_IMPEDENCE spelled as the SDK spells it).
enum {
  GR_CONTROL_DEFAULT = 0,
  GR_CONTROL_FORCE = 1,
  GR_CONTROL_IMPEDENCE = 2,
  GR_CONTROL_IDLE = 3,
  GR_CONTROL_REWIND = 4,
  GR_CONTROL_EFFECT = 5,
  GR_CONTROL_RESET = 6
};

/// A connection description: a device class, host, port, device and rate, or a named entry of
/// the SDK's registry (getDefault).
class vhtIOConn {
 public:
  vhtIOConn(const char* deviceClass, const char* host, const char* port, const char* device,
            const char* rate);
  /// The registry's entry `name` ("RightGrasp", ...), or nullptr when there is none.
  static vhtIOConn* getDefault(const char* name);
  const char* name() const noexcept { return name_; }

 private:
  char name_[64];
};

class vhtDevice {
 public:
  virtual ~vhtDevice();
  virtual int connect();
  virtual int disconnect();
  virtual int update();
  virtual double getLastUpdateTime();

 protected:
  bool connected_ = false;
  double last_update_ = 0.0;
};

class vhtCyberGrasp : public vhtDevice {
 public:
  vhtCyberGrasp(vhtIOConn* grasp, vhtIOConn* glove, bool doConnect = true);
  ~vhtCyberGrasp() override;
  int connect() override;
  int disconnect() override;
  int update() override;
  double getLastUpdateTime() override;
  /// Five values in 0..1, thumb..little; switches the unit to force mode.
  int setForce(double f[5]);
  void setMode(int mode);
  int getMode();
};
