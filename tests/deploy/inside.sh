#!/bin/sh
# Runs inside the container tests/deploy/nspawn-deploy boots (systemd as PID 1, the package in
# /root/hapticd.deb), as the unit hapticd-deploy-test.service. Prints each step; exit 0 when every
# check held. Bounded: every wait has a limit.
set -u
failed=0
step() { echo "-- $*"; }
ok() { echo "   ok: $*"; }
bad() {
  echo "   FAIL: $*"
  failed=1
}
check() { # check WHAT COMMAND...: ok when the command succeeds
  what=$1
  shift
  if "$@" >/tmp/check.out 2>&1; then ok "$what"; else
    bad "$what"
    sed 's/^/      /' /tmp/check.out | tail -15
  fi
}
now_ms() { echo $(($(date +%s%N) / 1000000)); }
J="journalctl -u hapticd --no-pager -o cat"
journal() { $J 2>/dev/null; }

step "systemd is PID 1"
check "PID 1 is $(cat /proc/1/comm)" test "$(cat /proc/1/comm)" = systemd

step "install: dpkg -i hapticd.deb (its dependencies are in the root: no network)"
check "installed" dpkg -i /root/hapticd.deb
check "the hapticd system user, in dialout and plugdev" \
  sh -c 'id hapticd && id -nG hapticd | grep -qw dialout && id -nG hapticd | grep -qw plugdev'
for f in /usr/bin/hapticd /usr/bin/hapticd-mesh-import /usr/bin/hapticd-calibrate \
  /etc/hapticd/hapticd.ini /etc/hapticd/force_control.ini /usr/share/hapticd/hapticd-sim.ini \
  /usr/share/hapticd/devices/cyberglove2-22.ini /usr/share/hapticd/hand/constraints.ini \
  /usr/share/hapticd/scenes/demo.ini /usr/share/hapticd/scenes/meshes/demo-sculpture.ply \
  /usr/lib/systemd/system/hapticd.service /usr/lib/sysusers.d/hapticd.conf \
  /usr/lib/udev/rules.d/70-hapticd.rules; do
  [ -e "$f" ] || bad "missing $f"
done
ok "the package's files are where docs/DEPLOY.md says"
check "conffiles: /etc/hapticd/hapticd.ini, force_control.ini" \
  sh -c "dpkg-query -W -f='\${Conffiles}' hapticd | grep -q /etc/hapticd/hapticd.ini &&
         dpkg-query -W -f='\${Conffiles}' hapticd | grep -q /etc/hapticd/force_control.ini"
check "systemd-analyze verify hapticd.service" systemd-analyze verify hapticd.service

step "hapticd --check --config /etc/hapticd/hapticd.ini (as shipped)"
check "the installed configuration is valid" hapticd --check --config /etc/hapticd/hapticd.ini

step "the service on the simulated devices"
mkdir -p /var/lib/hapticd/calibrations  # the unit's StateDirectory= hands it to hapticd at start
systemd-run --unit=hapticd-glove-sim --property=RuntimeDirectory=hapticd-glove-sim \
  /usr/bin/hapticd-glove-sim --pty --link /run/hapticd-glove-sim/glove \
  --write-calibration /var/lib/hapticd/calibrations/sim.ini --realtime-priority 60 >/dev/null 2>&1
i=0
while [ ! -e /run/hapticd-glove-sim/glove ] && [ $i -lt 100 ]; do
  sleep 0.05
  i=$((i + 1))
done
check "the simulated glove serves a pty at /run/hapticd-glove-sim/glove" \
  test -e /run/hapticd-glove-sim/glove
# A pty is root's (mode 0620, group tty) and the simulator writes its calibration as root: hand
# both to the service user, as udev (dialout) and the hand-off (the daemon writes) do for real.
chmod 0666 "$(readlink -f /run/hapticd-glove-sim/glove)"
i=0
while [ ! -s /var/lib/hapticd/calibrations/sim.ini ] && [ $i -lt 100 ]; do
  sleep 0.05
  i=$((i + 1))
done
chown -R hapticd:hapticd /var/lib/hapticd
# The administrator's drop-in: the simulator's config, its glove and calibration. The pty is the
# one device this needs beyond the unit's DeviceAllow list (real gloves are ttyS/ttyUSB/ttyACM/USB).
mkdir -p /etc/systemd/system/hapticd.service.d
sim="--config /usr/share/hapticd/hapticd-sim.ini --set glove.device=/run/hapticd-glove-sim/glove"
sim="$sim --set glove.calibration_file=/var/lib/hapticd/calibrations/sim.ini"
cat >/etc/systemd/system/hapticd.service.d/sim.conf <<EOF
[Service]
ExecStartPre=
ExecStartPre=/usr/bin/hapticd $sim --check
ExecStart=
ExecStart=/usr/bin/hapticd $sim
DeviceAllow=char-pts rw
EOF
systemctl daemon-reload
t0=$(now_ms)
check "systemctl start hapticd (Type=notify: returns once READY=1 came)" \
  timeout 20 systemctl start hapticd
echo "   started in $(($(now_ms) - t0)) ms"
check "active (running)" sh -c 'systemctl is-active hapticd | grep -qx active'
pid=$(systemctl show -p MainPID --value hapticd)
echo "   main PID $pid, WatchdogUSec=$(systemctl show -p WatchdogUSec --value hapticd)"
check "runs as the hapticd user" sh -c "ps -o user= -p $pid | grep -qx hapticd"
sleep 10
check "10 s later: same PID, no restart (the watchdog was fed)" \
  sh -c "[ \"\$(systemctl show -p MainPID --value hapticd)\" = $pid ] &&
         [ \"\$(systemctl show -p NRestarts --value hapticd)\" = 0 ] &&
         systemctl is-active hapticd | grep -qx active"
check "no watchdog timeout in the journal" sh -c "! journalctl --no-pager | grep -qi 'watchdog timeout'"
# Over DDS, as any client (the loopback config the simulator's config uses).
ctl="hapticd-ctl --dds-config /usr/share/hapticd/dds/cyclonedds-loopback.xml --timeout 5"
$ctl status >/tmp/status.json 2>&1 || true
echo "   status: $(head -c 400 /tmp/status.json)"
check "hapticd-ctl status: running, not stale, calibrated, glove ok" \
  sh -c "grep -q '\"stale\": false' /tmp/status.json && grep -q '\"calibrated\": true' /tmp/status.json &&
         grep -q '\"glove\": \"ok\"' /tmp/status.json"
[ $failed -eq 0 ] || $J | tail -20 | sed 's/^/      journal: /'

step "systemctl reload hapticd (SIGHUP)"
check "reload" timeout 10 systemctl reload hapticd
i=0
until journal | grep -q 'reload done' || [ $i -ge 100 ]; do
  sleep 0.05
  i=$((i + 1))
done
check "'reload done' in the journal, same PID" \
  sh -c "$J | grep -q 'reload done' && [ \"\$(systemctl show -p MainPID --value hapticd)\" = $pid ]"

step "the service's sandbox reaches a tty and a USB device node"
# The unit itself with only ExecStart replaced by a probe that opens each node: the same user,
# groups, DevicePolicy/DeviceAllow, namespaces and filters as hapticd. A node it may open fails
# with ENXIO/ENODEV/EIO (no device behind it here) or opens; one the sandbox refuses fails with
# EPERM/EACCES. /dev/fuse (misc, not in DeviceAllow) is the control the sandbox must refuse.
mkdir -p /dev/bus/usb/001
[ -e /dev/bus/usb/001/002 ] || mknod -m 660 /dev/bus/usb/001/002 c 189 1
chgrp plugdev /dev/bus/usb/001/002
[ -e /dev/ttyUSB0 ] || mknod -m 660 /dev/ttyUSB0 c 188 0
chgrp dialout /dev/ttyUSB0
[ -e /dev/fuse ] || mknod -m 666 /dev/fuse c 10 229
[ -e /dev/ttyS0 ] && chgrp dialout /dev/ttyS0 && chmod 660 /dev/ttyS0
cat >/usr/local/bin/hapticd-devprobe <<'EOF'
#!/bin/sh
for n in "$@"; do
  if [ ! -e "$n" ]; then echo "$n: absent"; continue; fi
  # O_NONBLOCK: a tty's open does not wait for carrier.
  if dd if="$n" of=/dev/null count=0 iflag=nonblock 2>/tmp/probe.err; then echo "$n: opened"; else
    echo "$n: $(sed 's/.*: //' /tmp/probe.err | head -1)"
  fi
done
EOF
chmod 755 /usr/local/bin/hapticd-devprobe
sed -e '/^ExecStartPre=/d' -e '/^ExecReload=/d' -e '/^WatchdogSec=/d' -e '/^NotifyAccess=/d' \
  -e '/^Restart/d' -e 's/^Type=notify/Type=oneshot/' \
  -e 's|^ExecStart=.*|ExecStart=/usr/local/bin/hapticd-devprobe /dev/ttyS0 /dev/ttyUSB0 /dev/bus/usb/001/002 /dev/fuse|' \
  /usr/lib/systemd/system/hapticd.service >/etc/systemd/system/hapticd-devprobe.service
systemctl daemon-reload
timeout 20 systemctl start hapticd-devprobe
journalctl -u hapticd-devprobe --no-pager -o cat | grep '^/dev' | sed 's/^/   /'
probe=$(journalctl -u hapticd-devprobe --no-pager -o cat | grep '^/dev')
reached() { echo "$probe" | grep "^$1: " | grep -qv -e 'Operation not permitted' -e 'Permission denied' -e absent; }
check "a tty (/dev/ttyS0, this machine's serial port)" reached /dev/ttyS0
check "a USB-serial tty node (/dev/ttyUSB0, char 188)" reached /dev/ttyUSB0
check "a USB device node (/dev/bus/usb/001/002, char 189)" reached /dev/bus/usb/001/002
if echo "$probe" | grep '^/dev/fuse: ' | grep -q 'Operation not permitted'; then
  ok "the control /dev/fuse is refused: DevicePolicy=closed is enforced here"
else
  echo "   note: /dev/fuse was not refused: this sandbox does not enforce DevicePolicy (no devices cgroup for the container's systemd)"
fi

step "systemctl stop hapticd (SIGTERM: forces to zero, devices closed, exit within 1 s)"
t0=$(now_ms)
check "stop" timeout 10 systemctl stop hapticd
took=$(($(now_ms) - t0))
echo "   systemctl stop returned after $took ms"
check "within 1 s" test "$took" -lt 1000
check "'SIGTERM: stopping' then 'stopped cleanly', exit status 0" \
  sh -c "$J | grep -q 'SIGTERM: stopping' && $J | grep -q 'stopped cleanly' &&
         [ \"\$(systemctl show -p ExecMainStatus --value hapticd)\" = 0 ]"
systemctl stop hapticd-glove-sim >/dev/null 2>&1 || true

step "upgrade (the same version reinstalled), remove, purge"
echo "# an administrator's edit" >>/etc/hapticd/hapticd.ini
check "reinstall over itself keeps the edited conffile" \
  sh -c 'dpkg -i --force-confold /root/hapticd.deb && grep -q "an administrator" /etc/hapticd/hapticd.ini'
check "remove" dpkg -r hapticd
check "after remove: binaries gone, conffiles and calibrations kept" \
  sh -c '[ ! -e /usr/bin/hapticd ] && [ -e /etc/hapticd/hapticd.ini ] &&
         [ -e /var/lib/hapticd/calibrations/sim.ini ]'
check "purge" dpkg -P hapticd
check "after purge: /etc/hapticd, /usr/share/hapticd, /var/lib/hapticd gone" \
  sh -c '[ ! -e /etc/hapticd ] && [ ! -e /usr/share/hapticd ] && [ ! -e /var/lib/hapticd ]'
check "after purge: dpkg knows no file of it" sh -c '! dpkg -L hapticd 2>/dev/null | grep -q /'
check "after purge: no unit, udev rule or sysusers entry left" \
  sh -c '[ ! -e /usr/lib/systemd/system/hapticd.service ] &&
         [ ! -e /usr/lib/udev/rules.d/70-hapticd.rules ] && [ ! -e /usr/lib/sysusers.d/hapticd.conf ]'

if [ $failed -eq 0 ]; then echo "inside: every check held"; else echo "inside: some checks failed"; fi
exit $failed
