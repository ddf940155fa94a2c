#!/bin/bash
# libmagsep installed (cmake --install into a temporary prefix) is usable from C: a 20-line
# program that includes only <magsep/magsep.h>, built with nothing but
# `cc prog.c $(pkg-config --cflags --libs magsep)`, loads tests/data/cases/settle-small.yaml,
# steps it 100 steps and prints what it finds; checked against the case (300 beads) and against
# free fall (fed at -0.3 m/s, no fluid, nothing touching yet: v_z = -0.3 - 9.81 t).
. "$MS_SOURCE_DIR/tests/cli/lib.sh"
cd "$WORK" || exit 1
command -v pkg-config >/dev/null || { echo "install_c: pkg-config missing: skipped"; exit 77; }
"${MS_CMAKE:-cmake}" --install "$MS_BINARY_DIR" --prefix "$WORK/prefix" >install.out 2>&1
RC=$?
expect_rc 0 "cmake --install into a temporary prefix"
[ "$RC" -eq 0 ] || sed 's/^/    | /' install.out >&2
pc=$(find "$WORK/prefix" -name magsep.pc | head -1)
[ -n "$pc" ] && ok || fail "no magsep.pc installed"
for h in magsep.h base.h dem.h io.h; do check "include/magsep/$h installed" test -f "$WORK/prefix/include/magsep/$h"; done
check "libmagsep installed" test -n "$(find "$WORK/prefix" -name 'libmagsep.*' | head -1)"
check "the magsep program installed" test -x "$WORK/prefix/bin/magsep"
cat >prog.c <<'C'
#include <magsep/magsep.h>
#include <stdio.h>
int main(int argc, char** argv)
{
    ms_case* c = NULL;
    if (argc < 2 || ms_case_load(argv[1], stderr, &c) != MS_OK) return 2;
    ms_status st;
    ms_world* w = ms_world_create(&c->world, &st);
    if (!w) { fprintf(stderr, "%s\n", ms_last_error()); return 1; }
    if (ms_world_step(w, 0) != MS_OK || ms_world_step(w, 100) != MS_OK) { fprintf(stderr, "%s\n", ms_last_error()); return 1; }
    ms_particle_view v = ms_world_particles(w);
    double vz = 0;
    for (size_t i = 0; i < v.n; i++) vz += v.v[3 * i + 2] / (double)v.n;
    printf("%s %zu %.17g %.17g\n", ms_version(), v.n, ms_world_time(w), vz);
    ms_world_destroy(&w);
    ms_case_free(&c);
    return 0;
}
C
export PKG_CONFIG_PATH="$(dirname "$pc")"
flags=$(pkg-config --cflags --libs magsep 2>pc.err)
RC=$?
expect_rc 0 "pkg-config --cflags --libs magsep"
case "$flags" in *"-I$WORK/prefix/"*) ok ;; *) fail "pkg-config --cflags does not point into the prefix: $flags" ;; esac
# shellcheck disable=SC2086
cc -std=c17 -o prog prog.c $flags >cc.out 2>&1
RC=$?
expect_rc 0 "cc prog.c \$(pkg-config --cflags --libs magsep)"
[ "$RC" -eq 0 ] || sed 's/^/    | /' cc.out >&2
OMP_NUM_THREADS=1 ./prog "$SETTLE" >prog.out 2>prog.err
RC=$?
expect_rc 0 "the program runs"
read -r ver n t vz <prog.out
echo "prog: magsep $ver, $n particles, t = $t s, mean v_z = $vz m/s"
want_ver=$("$MAGSEP" --version | cut -d' ' -f2)
check "ms_version() $ver == magsep --version $want_ver" test "$ver" = "$want_ver"
check "300 particles (the case's count), got $n" test "$n" = 300
"$PY" -c "
import sys
t, vz = float(sys.argv[1]), float(sys.argv[2])
ok = abs(t - 100 * 1.25e-6) < 1e-15 and abs(vz - (-0.3 - 9.81 * t)) < 1e-12
sys.exit(0 if ok else 'free fall: t = %r, v_z = %r, expected %r' % (t, vz, -0.3 - 9.81 * t))" "$t" "$vz" && ok || fail "not free fall: t $t vz $vz"
finish
