#!/bin/sh
# Builds the Debian package of a build folder with CPack and checks it as
# dpkg would see it: the control fields (dependencies are Debian package
# names), the file list (the program, every unit, the sysusers.d entry, the
# configs as conffiles), then an install into a scratch root with `dpkg -x`,
# where every unit's ExecStart names the packaged program and that program
# runs. Skips (exit 77) without cpack, dpkg-deb or dpkg-shlibdeps.
#   check_deb.sh BUILD_DIR CPACK UNIT_NAME...
set -eu
build="$1"
cpack="$2"
shift 2
for tool in "$cpack" dpkg-deb dpkg-shlibdeps; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "$tool is not installed: skipped"
    exit 77
  fi
done
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
fail() {
  echo "check_deb: $*" >&2
  exit 1
}

"$cpack" -G DEB --config "$build/CPackConfig.cmake" -B "$scratch/out" >"$scratch/cpack.log" 2>&1 ||
  {
    cat "$scratch/cpack.log" >&2
    fail "cpack failed"
  }
deb="$(find "$scratch/out" -maxdepth 1 -name 'scanimate_*.deb' | head -n 1)"
[ -n "$deb" ] || fail "cpack wrote no scanimate_*.deb (see $scratch/cpack.log)"
echo "package: $(basename "$deb") ($(du -k "$deb" | cut -f1) KiB)"

# Control fields.
package="$(dpkg-deb -f "$deb" Package)"
[ "$package" = "scanimate" ] || fail "Package is '$package', not scanimate"
depends="$(dpkg-deb -f "$deb" Depends)"
echo "Depends: $depends"
# Each library the program links comes from a Debian package by name
# (dpkg-shlibdeps), e.g. libzmq5 and libcholmod3 (Ceres is linked statically).
for needed in libzmq5 libcholmod libopencv-core libyaml-cpp libsystemd0 systemd; do
  echo "$depends" | grep -q "$needed" || fail "Depends lacks $needed: $depends"
done

# Files.
dpkg-deb -c "$deb" | awk '{print $NF}' | sed 's|^\./|/|' >"$scratch/files"
expect_file() {
  grep -qx "$1" "$scratch/files" || fail "the package lacks $1 (it has: $(tr '\n' ' ' <"$scratch/files"))"
}
prefix="$(dpkg-deb -c "$deb" | awk '{print $NF}' | sed -n 's|^\./\(.*\)/bin/scanimate$|/\1|p')"
[ -n "$prefix" ] || fail "the package has no bin/scanimate"
expect_file "$prefix/bin/scanimate"
for unit in "$@"; do
  grep -q "/systemd/system/$unit\$" "$scratch/files" || fail "the package lacks the unit $unit"
done
grep -q "/sysusers.d/scanimate.conf\$" "$scratch/files" || fail "the package lacks sysusers.d/scanimate.conf"
dpkg-deb --ctrl-tarfile "$deb" | tar -x -C "$scratch" ./conffiles ./postinst ||
  fail "the package has no conffiles or postinst"
[ -s "$scratch/conffiles" ] || fail "conffiles is empty"
while read -r config; do
  expect_file "$config"
done <"$scratch/conffiles"
echo "conffiles: $(tr '\n' ' ' <"$scratch/conffiles")"

# Installed into a scratch root: the units run the packaged program.
root="$scratch/root"
dpkg -x "$deb" "$root"
for unit in "$@"; do
  unit_file="$(find "$root" -path "*/systemd/system/$unit" | head -n 1)"
  program="$(sed -n 's/^ExecStart=\([^ ]*\).*/\1/p' "$unit_file")"
  [ -n "$program" ] || continue # scanimate.target has no ExecStart
  [ -x "$root$program" ] || fail "$unit runs $program, which the package does not install"
done
"$root$prefix/bin/scanimate" --help >"$scratch/help" || fail "the packaged program does not run"
grep -q "retarget" "$scratch/help" || fail "the packaged program's --help lists no subcommands"
echo "installed into a scratch root: $(wc -l <"$scratch/files") paths, the program runs"
