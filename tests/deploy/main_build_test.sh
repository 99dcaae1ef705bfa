#!/usr/bin/env bash
# The main job builds only what it needs (issue 18): on a clean copy of the tree (the files git
# tracks, as a fresh clone has them) and a fresh build directory, `deploy/build --main` -- the
# build step of deploy/run -- compiles no source of tests/ and links the `dofc` executable,
# while plain `deploy/build` -- the build step of deploy/test, which .ci/run calls -- still
# compiles the tests. Nothing is compiled: Ninja only lists its commands (dry run); the graph is
# CMake's, the same as the Makefiles' that deploy/build uses by default.
# Usage: main_build_test.sh SOURCE_DIR
set -euo pipefail
src="$(cd "${1:?source dir}" && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# deploy/run builds with --main, deploy/test with everything, .ci/run calls deploy/test exactly.
grep -Eq '^"\$root/deploy/build" --main( |$)' "$src/deploy/run" ||
  fail "deploy/run does not call 'deploy/build --main'"
grep -Eq '^"\$root/deploy/build"$' "$src/deploy/test" ||
  fail "deploy/test does not call plain 'deploy/build'"
[ "$(grep -Ev '^\s*(#|$)' "$src/.ci/run" | tail -1)" = "deploy/test" ] ||
  fail ".ci/run does not end with 'deploy/test'"

# A clean copy: tracked files plus new ones not yet committed, never a build directory.
mkdir "$tmp/src"
if git -C "$src" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  (cd "$src" && git ls-files -z --cached --others --exclude-standard |
     grep -zv '^build/' | xargs -0 -I{} cp --parents -- {} "$tmp/src/" 2>/dev/null || true)
else
  (cd "$src" && tar --exclude=./build --exclude=./tests/js/node_modules -cf - .) |
    (cd "$tmp/src" && tar -xf -)
fi
[ -x "$tmp/src/deploy/build" ] || fail "the clean copy has no deploy/build"

list() {  # list NAME [--main]: the commands a fresh build would run
  local name="$1"
  shift
  CMAKE_GENERATOR=Ninja DOFC_BUILD_DIR="$tmp/build-$name" DOFC_BUILD_DRY_RUN=1 \
    "$tmp/src/deploy/build" "$@" > "$tmp/$name.txt" 2> "$tmp/$name.err" ||
    { cat "$tmp/$name.err" >&2; fail "deploy/build $* (dry run) failed"; }
  grep -Eo -- ' -c [^ ]+\.(cc|cpp|c)( |$)' "$tmp/$name.txt" | sed -E 's/^ -c //; s/ $//' | sort -u \
    > "$tmp/$name.sources"
}
list main --main
list all

main_count=$(wc -l < "$tmp/main.sources")
all_count=$(wc -l < "$tmp/all.sources")
[ "$main_count" -gt 20 ] || fail "the main build compiles only $main_count sources (dry run not understood?)"
if grep -q "^$tmp/src/tests/" "$tmp/main.sources"; then
  grep "^$tmp/src/tests/" "$tmp/main.sources" | head -5 >&2
  fail "the main job's build compiles test sources"
fi
grep -Eq -- '-o (\S*/)?dofc( |$)' "$tmp/main.txt" || fail "the main job's build does not link dofc"
tests_in_all=$(grep -c "^$tmp/src/tests/" "$tmp/all.sources" || true)
[ "$tests_in_all" -gt 10 ] || fail "deploy/build (deploy/test's step) compiles only $tests_in_all test sources"
echo "main job: $main_count sources (dofc and its libraries); deploy/test: $all_count sources ($tests_in_all of tests/)"
