#!/bin/sh
# Installs rigmap the way the README's "Deploying" section describes, under DESTDIR (default /):
# the binary, /etc/rigmap (the config, the armatures, the examples), the udev rules and the
# systemd unit. The layout mirrors config/: an example copied over /etc/rigmap/rigmap.toml
# finds its armature in /etc/rigmap/armatures/. The config is not overwritten if it exists.
#
#   sudo tools/install.sh                 # onto this machine
#   tools/install.sh /tmp/root            # into a scratch root (what CI checks)
#
# BIN names the binary to install (default target/release/rigmap).
set -eu
root="${1:-/}"
cd "$(dirname "$0")/.."
bin="${BIN:-target/release/rigmap}"
[ -x "$bin" ] || { echo "install.sh: $bin not found: run cargo build --release first" >&2; exit 1; }
install -D -m 755 "$bin" "$root/usr/local/bin/rigmap"
install -d -m 755 "$root/etc/rigmap/armatures" "$root/etc/rigmap/examples"
[ -e "$root/etc/rigmap/rigmap.toml" ] || install -m 644 config/rigmap.toml "$root/etc/rigmap/rigmap.toml"
install -m 644 config/armatures/*.toml "$root/etc/rigmap/armatures/"
install -m 644 config/examples/*.toml "$root/etc/rigmap/examples/"
install -D -m 644 systemd/99-rigmap.rules "$root/etc/udev/rules.d/99-rigmap.rules"
install -D -m 644 systemd/rigmap.service "$root/etc/systemd/system/rigmap.service"
echo "installed under $root"
