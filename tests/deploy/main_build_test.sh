#!/usr/bin/env bash
# The main job builds only what it needs (issue 18): on a clean copy of the tree (the files git
# tracks, as a fresh clone has them) and a fresh build directory, `deploy/build --main` -- the
# build step of deploy/run -- compiles no source of tests/ and links the `dofc` executable,
# while plain `deploy/build` -- the build step of deploy/test, which .ci/run calls -- still
# compiles the tests. Nothing is compiled: Ninja only lists its commands (dry run); the graph is
# CMake's (deploy/build uses Ninja for a fresh directory when it is installed, else Makefiles).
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
  grep -Eo -- ' -c [^ ]+\.(cc|cpp|cxx|c)( |$)' "$tmp/$name.txt" | sed -E 's/^ -c //; s/ $//' |
    sort -u > "$tmp/$name.compiled"
  # A unity source (the main profile's batches, CMAKE_UNITY_BUILD) stands for the sources it
  # includes; CMake writes it when it generates the build, so it is there for the dry run.
  : > "$tmp/$name.sources"
  while read -r f; do
    case "$f" in
      */Unity/unity_*)
        [ -f "$f" ] || fail "unity source $f not written by the configure step"
        sed -nE 's/^#include "(.*)"$/\1/p' "$f" >> "$tmp/$name.sources"
        ;;
      *) echo "$f" >> "$tmp/$name.sources" ;;
    esac
  done < "$tmp/$name.compiled"
  sort -u -o "$tmp/$name.sources" "$tmp/$name.sources"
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
# The main job compiles every source of the libraries dofc links (in unity batches or alone),
# so a source left out of both would show here; the full build batches nothing.
grep -q '/Unity/unity_' "$tmp/main.compiled" || fail "the main job's build has no unity batch"
if grep -q '/Unity/unity_' "$tmp/all.compiled"; then fail "deploy/build (full) uses unity batches"; fi
missing=$(comm -23 <(grep -v "^$tmp/src/tests/" "$tmp/all.sources" | grep -v "^$tmp/build-" | sort) \
                   <(grep -v "^$tmp/build-" "$tmp/main.sources" | sort) | grep -c . || true)
echo "main job: $main_count sources (dofc and its libraries) in $(wc -l < "$tmp/main.compiled") compile units; deploy/test: $all_count sources ($tests_in_all of tests/); $missing non-test sources of the full build not in the main job's"
