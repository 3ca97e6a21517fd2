/* A force-device plug-in for the loader's tests, in plain C (the ABI is C): a wrist or finger
 * unit that records what it was told and misbehaves on request. test_plugin_state() gives the test
 * the knobs. Built several times (tests/daemon/CMakeLists.txt) with one of:
 *   TP_WRONG_VERSION  the table claims ABI version 99
 *   TP_REFUSES        the entry point returns NULL (serves no version of the daemon's)
 *   TP_NO_ENTRY       no entry point at all
 *   TP_NULL_WRITE     write_wrist and write_fingers are NULL
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "hapticd/force_control/force_device_abi.h"

typedef struct test_plugin_state {
  int opens, closes, recovers;
  int health;          /* what health() answers (enum hapticd_force_health) */
  int status;          /* what read/write answer (a status code, or garbage) */
  int pose;            /* 0 good, 1 NaN position, 2 sample time in the future, 3 norm 2 q */
  long call_us;        /* each servo call busy-waits this long */
  double force_n[3];   /* the last write_wrist */
  double tension_n[5]; /* the last write_fingers */
  int writes;
  char config[128]; /* plugin_config of the last open */
  char config_dir[256];
} test_plugin_state;

static test_plugin_state state = {0,  0, 0,         HAPTICD_FORCE_HEALTH_OK, HAPTICD_FORCE_OK,
                                  0,  0, {0, 0, 0}, {0, 0, 0, 0, 0},         0,
                                  "", ""};
static int handle_storage;

__attribute__((visibility("default"))) test_plugin_state* test_plugin_state_get(void) {
  return &state;
}

static unsigned long long now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (unsigned long long)ts.tv_sec * 1000000000ull + (unsigned long long)ts.tv_nsec;
}

static void spend(void) {
  if (state.call_us <= 0) return;
  const unsigned long long end = now_ns() + (unsigned long long)state.call_us * 1000ull;
  while (now_ns() < end) {
  }
}

static int check(const char* config, const char* config_dir, const hapticd_force_profile* p,
                 char* err, size_t len) {
  (void)config_dir;
  (void)p;
  if (strcmp(config, "bad") == 0) {
    snprintf(err, len, "the test plug-in refuses 'bad'");
    return 1;
  }
  return 0;
}

static void* open_dev(const char* config, const char* config_dir, const hapticd_force_profile* p,
                      char* err, size_t len) {
  if (check(config, config_dir, p, err, len) != 0) return NULL;
  snprintf(state.config, sizeof state.config, "%s", config);
  snprintf(state.config_dir, sizeof state.config_dir, "%s", config_dir);
  ++state.opens;
  return &handle_storage;
}

static int read_wrist(void* h, hapticd_force_wrist_sample* out) {
  (void)h;
  spend();
  out->time_ns = state.pose == 2 ? now_ns() + 1000000000ull : now_ns();
  out->position_m[0] = state.pose == 1 ? NAN : 0.1;
  out->position_m[1] = 0.2;
  out->position_m[2] = 0.3;
  out->orientation_wxyz[0] = state.pose == 3 ? 2.0 : 1.0;
  out->orientation_wxyz[1] = out->orientation_wxyz[2] = out->orientation_wxyz[3] = 0.0;
  return state.status;
}

/* What both writes do: spend the call's time, keep what was written in `last` (`bytes` long),
 * count the write. */
static int keep_write(double* last, const double* values, size_t bytes) {
  spend();
  memcpy(last, values, bytes);
  ++state.writes;
  return state.status;
}

__attribute__((unused)) static int write_wrist(void* h, const double f[3]) {
  (void)h;
  return keep_write(state.force_n, f, sizeof state.force_n);
}

__attribute__((unused)) static int write_fingers(void* h, const double t[5]) {
  (void)h;
  return keep_write(state.tension_n, t, sizeof state.tension_n);
}

static int health(void* h) {
  (void)h;
  return state.health;
}

static int recover(void* h) {
  (void)h;
  ++state.recovers;
  return HAPTICD_FORCE_ERROR;
}

static void fault_reason(void* h, char* buf, size_t len) {
  (void)h;
  snprintf(buf, len, "%s", state.health == HAPTICD_FORCE_HEALTH_ERROR ? "test e-stop" : "");
}

static void close_dev(void* h) {
  (void)h;
  ++state.closes;
}

__attribute__((unused)) static const hapticd_force_calls table = {
#ifdef TP_WRONG_VERSION
    99u,
#else
    HAPTICD_FORCE_ABI_VERSION,
#endif
    sizeof(hapticd_force_calls),
    "test",
    check,
    open_dev,
    read_wrist,
#ifdef TP_NULL_WRITE
    NULL,
    NULL,
#else
    write_wrist,
    write_fingers,
#endif
    health,
    recover,
    fault_reason,
    close_dev,
    NULL,
};

#ifndef TP_NO_ENTRY
__attribute__((visibility("default"))) const hapticd_force_calls* hapticd_force_plugin(
    uint32_t daemon_abi_version) {
  (void)daemon_abi_version;
#ifdef TP_REFUSES
  return NULL;
#else
  return &table;
#endif
}
#else
__attribute__((visibility("default"))) const hapticd_force_calls* not_the_entry(void) {
  return &table;
}
#endif
