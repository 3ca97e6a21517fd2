/* The force-device plug-in ABI: how hapticd reaches a CyberForce (wrist) or CyberGrasp (fingers)
 * it does not link. Plain C (C99 and C++), so a plug-in can be built by any compiler, against any
 * SDK, without hapticd's headers or C++ runtime. docs/FORCE_DEVICES.md tells the whole contract.
 *
 * A plug-in is a shared object exporting one symbol, HAPTICD_FORCE_PLUGIN_ENTRY:
 *
 *   const hapticd_force_calls* hapticd_force_plugin(uint32_t daemon_abi_version);
 *
 * which returns its table of calls (static storage, valid until the object is unloaded), or NULL
 * when it cannot serve `daemon_abi_version`. The daemon refuses a table whose abi_version is not
 * its own HAPTICD_FORCE_ABI_VERSION, whose struct_size is smaller than the daemon's, or with a
 * NULL call the device's kind needs. One handle is one device (wrist or fingers, from the
 * profile's kind); one plug-in may serve several handles.
 *
 * Threads and time (the daemon keeps to it; a plug-in may rely on it):
 *  - check, open, fault_reason, close: the daemon's control thread (set-up / diagnostics), never
 *    the servo. open may block up to 5 s (connect, handshake), close up to 1 s (put the unit
 *    idle); check opens no device (it may read files).
 *  - read_wrist, write_wrist, write_fingers, health, recover: the servo thread, once per tick
 *    (recover at most every 20 ms while health says error). They must not block, sleep, or take
 *    a lock another thread may hold for long. The calls one tick makes to one device (health,
 *    recover when due, then the read or the write) together return within the call budget
 *    (500 us by default, key `plugin_call_budget_us`); a device whose ticks overrun it three
 *    times in a row is faulted by the daemon until a tick is in time again. A call that never
 *    returns stalls the servo: the daemon cannot zero that unit's output, its own watchdog must
 *    (and systemd's watchdog restarts the daemon).
 *  - inject_fault: any thread (a test hook; may be NULL).
 *  - One handle's servo calls never run concurrently with each other; fault_reason and
 *    inject_fault may run concurrently with them and must be thread-safe.
 *
 * Safety stays with the daemon: the force it writes is already finite and clamped to the profile
 * (wrist norm and actuated axes, finger tensions in [0, max_force_n]); a non-finite or future
 * pose, a failed call or an error health faults the force controller, which ramps the force to
 * zero and then writes exact zero. A plug-in must itself zero the unit's output when it stops
 * hearing from the daemon (close, or no write for its own watchdog period).
 */
#ifndef HAPTICD_FORCE_CONTROL_FORCE_DEVICE_ABI_H
#define HAPTICD_FORCE_CONTROL_FORCE_DEVICE_ABI_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** The version of this table. Any change to a struct or a call's meaning increments it. */
#define HAPTICD_FORCE_ABI_VERSION 1u
/** The one exported symbol, as a string for dlsym. */
#define HAPTICD_FORCE_PLUGIN_ENTRY "hapticd_force_plugin"

/** Status of a call. */
enum hapticd_force_status {
  HAPTICD_FORCE_OK = 0,         /**< done */
  HAPTICD_FORCE_NOT_ACTIVE = 1, /**< the unit is not (yet, or any more) accepting commands */
  HAPTICD_FORCE_ERROR = 2 /**< failed: the unit is in error, or the call could not be served */
};

/** What the unit is doing, as health() reports it. */
enum hapticd_force_health {
  HAPTICD_FORCE_HEALTH_CONNECTING = 1, /**< up, not (yet) active */
  HAPTICD_FORCE_HEALTH_OK = 2,         /**< active: poses valid, commands applied */
  HAPTICD_FORCE_HEALTH_ERROR = 3       /**< in error (e-stop, lost link): output zero; recover() */
};

/** Which device a profile describes. */
enum hapticd_force_kind {
  HAPTICD_FORCE_WRIST = 1,  /**< CyberForce-like: 6-DOF wrist pose in, 3-DOF force out */
  HAPTICD_FORCE_FINGERS = 2 /**< CyberGrasp-like: five pull-only tensions out */
};

/** The device profile (a file of config/devices) as the daemon loaded it. Units in the names. */
typedef struct hapticd_force_profile {
  const char* file;  /**< absolute path of the profile file */
  const char* model; /**< its `model` */
  uint32_t kind;     /**< enum hapticd_force_kind */
  uint32_t channels; /**< 1 for the wrist, 5 for the fingers */
  double max_force_n;
  double continuous_force_n;
  double max_stiffness_n_per_m;
  double loop_rate_hz;
  double workspace_min_m[3]; /**< wrist: the tracked workspace box, world frame */
  double workspace_max_m[3];
  uint8_t actuated_axes[3]; /**< wrist: 1 where the force acts along that world axis */
  uint8_t pull_only;        /**< fingers: tensions are >= 0 */
} hapticd_force_profile;

/** One tracked wrist sample. */
typedef struct hapticd_force_wrist_sample {
  uint64_t time_ns;           /**< CLOCK_MONOTONIC when the unit measured it (not when read) */
  double position_m[3];       /**< wrist position, world frame */
  double orientation_wxyz[4]; /**< wrist in world, a unit quaternion (w, x, y, z) */
} hapticd_force_wrist_sample;

typedef struct hapticd_force_calls {
  uint32_t abi_version; /**< HAPTICD_FORCE_ABI_VERSION the plug-in was built against */
  uint32_t struct_size; /**< sizeof(hapticd_force_calls) the plug-in was built with */
  const char* name;     /**< short name for messages ("sim", "udp") */

  /** Validates `config` for `profile` without opening anything (hapticd --check). 0 when good,
   * else non-zero with a message in err (NUL-terminated, at most err_len bytes). May be NULL. */
  int (*check)(const char* config, const char* config_dir, const hapticd_force_profile* profile,
               char* err, size_t err_len);
  /** Opens the device and brings it to active. `config` is the `plugin_config` value (opaque to
   * the daemon), `config_dir` the folder of the daemon's configuration file (for relative paths
   * in config). Returns the handle, or NULL with a message in err. */
  void* (*open)(const char* config, const char* config_dir, const hapticd_force_profile* profile,
                char* err, size_t err_len);
  /** Wrist only: the latest tracked sample. */
  int (*read_wrist)(void* handle, hapticd_force_wrist_sample* out);
  /** Wrist only: the force (N, world frame) to hold from now until the next write. */
  int (*write_wrist)(void* handle, const double force_n[3]);
  /** Fingers only: the tensions (N, thumb..little) to hold from now until the next write. */
  int (*write_fingers)(void* handle, const double tension_n[5]);
  /** enum hapticd_force_health. */
  int (*health)(void* handle);
  /** In error: try once to bring the unit back to active (non-blocking). HAPTICD_FORCE_OK when
   * it is active again. */
  int (*recover)(void* handle);
  /** Why the unit is in error (or the last error), NUL-terminated into buf; "" when none. */
  void (*fault_reason)(void* handle, char* buf, size_t len);
  /** Output to zero, unit idle, handle freed. */
  void (*close)(void* handle);
  /** Test hook (may be NULL): the unit faults at its next servo call and stays in error for
   * duration_ns (recover refused meanwhile). */
  int (*inject_fault)(void* handle, uint64_t duration_ns);
} hapticd_force_calls;

/** The type of the exported entry point. */
typedef const hapticd_force_calls* (*hapticd_force_entry_fn)(uint32_t daemon_abi_version);

#ifdef __cplusplus
}
#endif

#endif /* HAPTICD_FORCE_CONTROL_FORCE_DEVICE_ABI_H */
