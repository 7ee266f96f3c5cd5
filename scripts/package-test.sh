#!/usr/bin/env bash
# pivotal as a library others build on, checked from the installed files only:
#   1. `cmake --install` into a fresh prefix; tests/consumer is configured and
#      built against it (find_package(pivotal)), calibrates the demo recording
#      and must print the p that `pivotal calibrate` writes;
#   2. CPack makes pivotal_<version>_amd64.deb from the same build (nothing is
#      compiled again); it is installed with apt-get (as root; else unpacked
#      with dpkg -x, its dependencies checked with apt-get --simulate), and the
#      installed `pivotal --version`, `pivotal calibrate` and `import pivotal`
#      run from a folder outside the source tree; then it is removed again.
# Usage: scripts/package-test.sh [BUILD_DIR]   (after scripts/build.sh)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-${PIVOTAL_BUILD_DIR:-$root/build}}" && pwd)"
work="$(mktemp -d)"
installed_deb=0
cleanup() {
  if [ "$installed_deb" = 1 ]; then DEBIAN_FRONTEND=noninteractive apt-get purge -y -q pivotal >/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
demo="$root/testdata/pivot_demo.igs.mha"
py=/usr/bin/python3
start=$(date +%s)

# The answer the program gives, to compare the others with.
"$build/apps/pivotal" calibrate "$demo" --tool Stylus -o "$work/tool.json" -q
expected=$("$py" -c 'import json,sys; p=json.load(open(sys.argv[1]))["tip_offset_mm"]; print(" ".join(repr(float(v)) for v in p))' "$work/tool.json")

# 1. The installed CMake package and a project built on it.
cmake --install "$build" --prefix "$work/prefix" >/dev/null
if find "$work/prefix/include" -name '*.h' -print0 | xargs -0 grep -lE '#include <(pcl|vtk|embree|igtl|nlohmann|tbb|oneapi)' ; then
  echo "package-test: an installed header includes a private dependency (above)" >&2; exit 1
fi
cmake -S "$root/tests/consumer" -B "$work/consumer" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
ninja -C "$work/consumer" >/dev/null
got=$(cd "$work" && ./consumer/calibrate_demo "$demo" Stylus | sed -n 's/^p = //p')
got=$("$py" -c 'import sys; print(" ".join(repr(float(v)) for v in sys.argv[1:]))' $got)
if [ "$got" != "$expected" ]; then
  echo "package-test: the consumer's p ($got) is not the program's ($expected)" >&2; exit 1
fi
echo "package-test: consumer built on the installed package: p = $got (as pivotal calibrate)"
PYTHONPATH="$work/prefix/lib/python3/dist-packages" "$py" -c \
  'import pivotal,sys; r=pivotal.calibrate_recording(sys.argv[1], tool="Stylus"); print("package-test: python from the prefix: p =", list(r.tip_offset_mm))' "$demo"

# 2. The Debian package.
(cd "$build" && cpack -G DEB >/dev/null)
deb=$(ls -t "$build"/pivotal_*_amd64.deb | head -1)
echo "package-test: $(basename "$deb"), $(du -h "$deb" | cut -f1); Depends: $(dpkg-deb -f "$deb" Depends)"
contents="$(dpkg-deb -c "$deb" | awk '{print $6}')"
for want in './usr/bin/pivotal' './usr/lib/libpivotal_cal.so.0.1' './usr/include/pivotal/cal/pivot.h' \
    './usr/lib/cmake/pivotal/pivotalConfig.cmake' './usr/lib/python3/dist-packages/pivotal/__init__.py' \
    './usr/share/doc/pivotal/library.md'; do
  grep -qxF "$want" <<<"$contents" || { echo "package-test: $want is not in the package" >&2; exit 1; }
done
grep -q '^./usr/lib/python3/dist-packages/pivotal/_pivotal.*\.so$' <<<"$contents" ||
  { echo "package-test: the Python module is not in the package" >&2; exit 1; }
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  if dpkg-query -W -f='${Status}' pivotal 2>/dev/null | grep -q "install ok installed"; then
    echo "package-test: a pivotal package is installed already; not touching it" >&2; exit 1
  fi
  installed_deb=1
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "$deb" >/dev/null
  bin=/usr/bin/pivotal
  pyenv=()  # Debian's python3 finds /usr/lib/python3/dist-packages itself
else
  apt-get install --simulate "$deb" >/dev/null
  dpkg -x "$deb" "$work/root"
  bin="$work/root/usr/bin/pivotal"
  pyenv=(env PYTHONPATH="$work/root/usr/lib/python3/dist-packages")
fi
if ldd "$bin" | grep -E "not found|$build|$root" ; then
  echo "package-test: the installed program loads libraries from the build tree or none (above)" >&2; exit 1
fi
cd "$work"
"$bin" --version
"$bin" calibrate "$demo" --tool Stylus -o "$work/deb-tool.json" -q
cmp <("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["tip_offset_mm"])' "$work/tool.json") \
    <("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["tip_offset_mm"])' "$work/deb-tool.json")
if [ "${#pyenv[@]}" = 0 ]; then
  # The CMake package as the .deb installs it, found under /usr with no hint.
  cmake -S "$root/tests/consumer" -B "$work/consumer-deb" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  ninja -C "$work/consumer-deb" >/dev/null
  grep -q 'pivotal_DIR:PATH=/usr/lib/cmake/pivotal' "$work/consumer-deb/CMakeCache.txt"
  got=$("$work/consumer-deb/calibrate_demo" "$demo" Stylus | sed -n 's/^p = //p')
  got=$("$py" -c 'import sys; print(" ".join(repr(float(v)) for v in sys.argv[1:]))' $got)
  [ "$got" = "$expected" ] || { echo "package-test: the consumer on the .deb gives p = $got, not $expected" >&2; exit 1; }
  echo "package-test: consumer built on the .deb's CMake package: the same p"
fi
"${pyenv[@]}" "$py" -c 'import pivotal,sys; assert pivotal.__file__.startswith(sys.argv[1]), pivotal.__file__; print("package-test: import pivotal", pivotal.__version__, "from", pivotal.__file__)' \
  "$(dirname "$(dirname "$bin")")"
echo "package-test: passed in $(( $(date +%s) - start )) s"
