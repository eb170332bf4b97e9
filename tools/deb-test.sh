#!/bin/bash
# Installs and removes rigmap's Debian package in a scratch root with dpkg itself, and checks
# what a Raspberry Pi owner would get: the files, the conffile, the rigmap user in dialout and
# plugdev, a unit systemd-analyze accepts, a binary whose examples all load, an edited config
# kept across a reinstall, and nothing of rigmap's left after a purge but its user.
#
#   tools/deb-test.sh target/debian/rigmap_0.1.0-1_amd64.deb
#
# The scratch root starts with this machine's dpkg database (so dependencies resolve as they
# would here) and a fresh system's accounts; maintainer scripts run with DPKG_ROOT set
# (--force-script-chrootless), as in a bootstrap.
set -euo pipefail
deb="$(realpath "$1")"
# Everything the test writes is in one scratch folder, removed however it ends.
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
root="$scratch/root"
mkdir "$root"
fail() { echo "deb-test: $*" >&2; exit 1; }
admin="$root/var/lib/dpkg"
mkdir -p "$admin/info" "$admin/updates" "$admin/triggers" "$root/etc"
cp /var/lib/dpkg/status "$admin/status"
# Those packages' files are this machine's, not the scratch root's: empty file lists.
dpkg-query -W -f='${binary:Package}\n' | while read -r p; do : >"$admin/info/$p.list"; done
: >"$admin/available"
printf 'root:x:0:0:root:/root:/bin/bash\n' >"$root/etc/passwd"
printf 'root:x:0:\ndialout:x:20:\nplugdev:x:46:\n' >"$root/etc/group"
printf 'root:*:19000:0:99999:7:::\n' >"$root/etc/shadow"
printf 'root:*::\ndialout:*::\nplugdev:*::\n' >"$root/etc/gshadow"
chmod 600 "$root/etc/shadow" "$root/etc/gshadow"
before="$scratch/before"
(cd "$root" && find . -path ./var/lib/dpkg -prune -o -path ./etc -prune -o -print | sort) >"$before"
dpkg_() { dpkg --root="$root" --force-script-chrootless --log=/dev/null "$@"; }

dpkg_ -i "$deb" || fail "dpkg -i failed"
for f in usr/bin/rigmap etc/rigmap/rigmap.toml etc/rigmap/armatures/lamp.toml \
    usr/lib/systemd/system/rigmap.service usr/lib/udev/rules.d/99-rigmap.rules \
    usr/lib/sysusers.d/rigmap.conf usr/share/man/man1/rigmap.1.gz \
    usr/share/bash-completion/completions/rigmap usr/share/zsh/vendor-completions/_rigmap \
    usr/share/fish/vendor_completions.d/rigmap.fish; do
    [[ -f "$root/$f" ]] || fail "/$f not installed"
done
ls "$root"/etc/rigmap/examples/*.toml >/dev/null || fail "no examples in /etc/rigmap/examples"
conffiles="$(dpkg-query --admindir="$admin" -W -f='${Conffiles}' rigmap)"
grep -q "/etc/rigmap/rigmap.toml" <<<"$conffiles" || fail "/etc/rigmap/rigmap.toml is not a conffile: $conffiles"
grep -q '^rigmap:x:[0-9]*:[0-9]*:[^:]*:/var/lib/rigmap:/usr/sbin/nologin$' "$root/etc/passwd" \
    || fail "no rigmap system user: $(cat "$root/etc/passwd")"
for g in dialout plugdev; do
    grep -q "^$g:x:[0-9]*:\(.*,\)\?rigmap\(,.*\)\?$" "$root/etc/group" || fail "rigmap is not in $g"
done
uid="$(awk -F: '$1 == "rigmap" { print $3 }' "$root/etc/passwd")"
((uid < 1000)) || fail "the rigmap user's uid $uid is not a system uid"
zcat "$root/usr/share/man/man1/rigmap.1.gz" | grep -q '^\.TH rigmap' || fail "the man page is not one"
bash -c "source '$root/usr/share/bash-completion/completions/rigmap' && complete -p rigmap" >/dev/null \
    || fail "the bash completions do not load"

# systemd reads the installed unit (with the installed binary where the unit names it).
mkdir "$scratch/unit"
unit="$scratch/unit/rigmap.service"
sed "s#/usr/bin/rigmap#$root/usr/bin/rigmap#" "$root/usr/lib/systemd/system/rigmap.service" >"$unit"
said="$(systemd-analyze verify "$unit" 2>&1)" || fail "systemd-analyze verify: $said"
[[ -z "$said" ]] || fail "systemd-analyze verify: $said"
grep -q '^ExecStart=/usr/bin/rigmap run --config /etc/rigmap/rigmap.toml$' "$root/usr/lib/systemd/system/rigmap.service" \
    || fail "the unit does not run /usr/bin/rigmap"

# The config and every example load where the package put them, in place and copied over it.
bin="$root/usr/bin/rigmap"
"$bin" check --config "$root/etc/rigmap/rigmap.toml" >/dev/null || fail "the installed config does not load"
cp "$root/etc/rigmap/rigmap.toml" "$root/etc/rigmap/rigmap.toml.orig"
for example in "$root"/etc/rigmap/examples/*.toml; do
    "$bin" check --config "$example" >/dev/null || fail "$example does not load"
    cp "$example" "$root/etc/rigmap/rigmap.toml"
    "$bin" check --config "$root/etc/rigmap/rigmap.toml" >/dev/null || fail "$example over rigmap.toml does not load"
done
mv "$root/etc/rigmap/rigmap.toml.orig" "$root/etc/rigmap/rigmap.toml"

# An edited config survives a reinstall, and a remove keeps it; a purge takes it.
echo "# edited" >>"$root/etc/rigmap/rigmap.toml"
dpkg_ --force-confold -i "$deb" || fail "reinstalling failed"
grep -q "^# edited$" "$root/etc/rigmap/rigmap.toml" || fail "a reinstall lost the edited config"
mkdir -p "$root/var/lib/rigmap" && touch "$root/var/lib/rigmap/state"
dpkg_ -r rigmap || fail "dpkg -r failed"
[[ ! -e "$root/usr/bin/rigmap" ]] || fail "dpkg -r left /usr/bin/rigmap"
grep -q "^# edited$" "$root/etc/rigmap/rigmap.toml" || fail "dpkg -r removed the edited config"
dpkg_ -P rigmap || fail "dpkg -P failed"
[[ ! -e "$root/etc/rigmap" ]] || fail "the purge left /etc/rigmap: $(find "$root/etc/rigmap")"
[[ ! -e "$root/var/lib/rigmap" ]] || fail "the purge left /var/lib/rigmap"
status="$(dpkg-query --admindir="$admin" -W -f='${db:Status-Status}' rigmap 2>/dev/null || true)"
[[ -z "$status" || "$status" == not-installed ]] || fail "rigmap is $status after the purge"
after="$scratch/after"
(cd "$root" && find . -path ./var/lib/dpkg -prune -o -path ./etc -prune -o -print | sort) >"$after"
left="$(comm -13 "$before" "$after")"
[[ -z "$left" ]] || fail "the purge left: $left"
echo "deb-test: $(basename "$deb") installs, works and purges cleanly"
