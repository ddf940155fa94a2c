#!/bin/bash
# The Python package installs from the checkout without downloading anything (pip with no
# build isolation, no index, no dependencies: they are Debian packages) into a temporary
# prefix, and the installed copy - not the checkout's - passes tests/python/test_magsep.py.
. "$MS_SOURCE_DIR/tests/cli/lib.sh"
cd "$WORK" || exit 1
if ! "$PY" -c "import numpy, pandas, yaml, vtk, setuptools, pip" 2>/dev/null; then
    echo "python_install: python3-numpy, -pandas, -yaml, -vtk9, -setuptools or -pip missing (tools/install-deps.sh): skipped"
    exit 77
fi
cp -r "$MS_SOURCE_DIR/python" src # pip builds in the source tree: keep the checkout clean
"$PY" -m pip install --no-build-isolation --no-deps --no-index --break-system-packages --disable-pip-version-check \
    --root-user-action=ignore --prefix "$WORK/prefix" ./src >pip.out 2>&1
RC=$?
expect_rc 0 "pip install ./python into a temporary prefix"
[ "$RC" -eq 0 ] || sed 's/^/    | /' pip.out >&2
pkg=$(find "$WORK/prefix" -path '*-packages/magsep/__init__.py' | head -1)
[ -n "$pkg" ] && ok || fail "no magsep/__init__.py under the prefix"
site=$(dirname "$(dirname "$pkg")")
ver=$(PYTHONPATH="$site" "$PY" -c "import magsep, os; print(magsep.__version__, os.path.dirname(magsep.__file__))")
check "the installed package is imported ($ver)" test "$ver" = "0.1.0 $site/magsep"
PYTHONPATH="$site" "$PY" "$MS_SOURCE_DIR/tests/python/test_magsep.py" >t.out 2>&1
RC=$?
expect_rc 0 "tests/python/test_magsep.py with the installed package"
sed 's/^/    | /' t.out
contains t.out "from $site/magsep" "test_magsep.py used the installed package"
finish
