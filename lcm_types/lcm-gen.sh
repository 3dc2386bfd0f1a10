#!/usr/bin/env bash
# The standard lcm-gen (Debian liblcm-bin) on lcm_types/lcm/*.lcm, one language per call:
#   lcm_types/lcm-gen.sh python OUT   OUT/walking/*.py (package `walking`)
#   lcm_types/lcm-gen.sh c OUT        OUT/walking_*.{h,c} (with typeinfo) and OUT/libwalking_lcmtypes.a
#   lcm_types/lcm-gen.sh java OUT     OUT/src/walking/*.java, OUT/classes, OUT/walking_lcmtypes.jar
# OUT is emptied first (CC, CFLAGS: the C compiler and its flags, default cc -O2). C and Java are compiled (cc; javac and jar with /usr/share/java/lcm.jar,
# Debian liblcm-java), so a broken output fails here, not in a user's build.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
lang=${1:?usage: lcm-gen.sh python|c|java OUT}
out=${2:?usage: lcm-gen.sh python|c|java OUT}
LCM_JAR=${LCM_JAR:-/usr/share/java/lcm.jar}
files=("$here"/lcm/*.lcm)

rm -rf "$out"
mkdir -p "$out"
case "$lang" in
  python)
    lcm-gen -p --ppath "$out" "${files[@]}"
    ;;
  c)
    lcm-gen -c --c-typeinfo --c-cpath "$out" --c-hpath "$out" "${files[@]}"
    for f in "$out"/*.c; do
      ${CC:-cc} ${CFLAGS:--O2} -fPIC -Wall -c -I"$out" -o "${f%.c}.o" "$f"
    done
    ar rcs "$out/libwalking_lcmtypes.a" "$out"/*.o
    rm -f "$out"/*.o
    ;;
  java)
    test -f "$LCM_JAR" || { echo "lcm-gen.sh: $LCM_JAR missing (Debian package liblcm-java)" >&2; exit 1; }
    lcm-gen -j --jpath "$out/src" "${files[@]}"
    # lcm-gen writes nested types fully qualified (`walking.footstep_t`); in controller_telemetry_t the
    # boolean field `walking` obscures the package `walking` there (JLS 6.4.2) and javac fails. Every
    # type is in package `walking`, so the simple name means the same class: the wire format and the
    # fingerprints are unchanged (tests/python/test_lcm_tools.py compares them).
    sed -i -E 's/\bwalking\.([A-Za-z0-9_]+_t)\b/\1/g' "$out"/src/walking/*.java
    javac -nowarn -encoding UTF-8 --release 11 -cp "$LCM_JAR" -d "$out/classes" "$out"/src/walking/*.java
    jar cf "$out/walking_lcmtypes.jar" -C "$out/classes" .
    ;;
  *)
    echo "lcm-gen.sh: unknown language '$lang' (python, c or java)" >&2
    exit 2
    ;;
esac
