#!/usr/bin/env python3
"""Compiles every translation unit that holds a lock with clang's
-Wthread-safety -Werror=thread-safety (syntax only), so ABSL_GUARDED_BY and
ABSL_EXCLUSIVE_LOCKS_REQUIRED are checked: GCC ignores them.

A unit holds a lock when its .cc file, or a project header it includes
directly, names absl::Mutex or one of Abseil's lock annotations. The flags
are the unit's own, read from the build's compile_commands.json (CMake writes
it: CMAKE_EXPORT_COMPILE_COMMANDS), with the compiler swapped for clang.

Also fails on a std::mutex, std::lock_guard, std::unique_lock or
std::scoped_lock in the project's sources: libstdc++ does not annotate them,
so the analysis cannot see what they guard (absl::Mutex and absl::MutexLock
are the project's locks, STYLE.md habit 8).

Usage: thread_safety_test.py SOURCE_DIR BUILD_DIR CLANGXX [ONLY]
  ONLY: a regular expression; only the units whose path matches it are
  compiled (for a quick check while editing one file).
"""
import concurrent.futures
import json
import os
import pathlib
import re
import shlex
import shutil
import subprocess
import sys

LOCK_TOKENS = re.compile(
    r"absl::Mutex|ABSL_(PT_)?GUARDED_BY|ABSL_(EXCLUSIVE|SHARED)_LOCKS_REQUIRED|"
    r"ABSL_LOCKS_EXCLUDED|ABSL_ACQUIRED_(AFTER|BEFORE)")
UNSEEN_LOCKS = re.compile(r"std::(mutex|lock_guard|unique_lock|scoped_lock|shared_mutex|timed_mutex)\b")
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
SOURCE_FOLDERS = ("core", "proto", "server", "client", "tests", "bench")
# GCC-only flags clang would warn about; nothing here changes what is parsed.
GCC_ONLY = re.compile(r"^-W(no-)?(maybe-uninitialized|class-memaccess|stringop-.*)$")
CLANG_FLAGS = ["-fsyntax-only", "-Wthread-safety", "-Werror=thread-safety",
               "-Wno-unknown-warning-option", "-ferror-limit=0"]


# A unit that must fail: a guarded member written without its lock. If it
# compiles, the flags no longer check anything and the test says so.
CANARY = """
#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
class Counter {
 public:
  void Add() { ++n_; }
 private:
  absl::Mutex mu_;
  int n_ ABSL_GUARDED_BY(mu_) = 0;
};
"""


def canary_fails(clangxx):
    result = subprocess.run([clangxx, "-x", "c++", "-std=c++20", "-"] + CLANG_FLAGS,
                            input=CANARY, capture_output=True, text=True)
    return result.returncode != 0 and "requires holding mutex" in result.stderr


def holds_lock(source_dir, cc_path):
    text = cc_path.read_text(errors="replace")
    if LOCK_TOKENS.search(text):
        return True
    for name in INCLUDE.findall(text):
        header = source_dir / name
        if not header.is_file():
            header = cc_path.parent / name
        if header.is_file() and LOCK_TOKENS.search(header.read_text(errors="replace")):
            return True
    return False


def clang_command(entry, clangxx):
    args = entry.get("arguments") or shlex.split(entry["command"])
    out = [clangxx]
    skip_next = False
    for arg in args[1:]:
        if skip_next:
            skip_next = False
            continue
        if arg == "-o":
            skip_next = True
            continue
        if arg == "-c" or GCC_ONLY.match(arg):
            continue
        out.append(arg)
    return out + CLANG_FLAGS


def check(entry, clangxx):
    result = subprocess.run(clang_command(entry, clangxx), cwd=entry["directory"],
                            capture_output=True, text=True)
    return entry["file"], result.returncode, result.stderr


def main():
    if len(sys.argv) not in (4, 5):
        print(__doc__, file=sys.stderr)
        return 2
    source_dir = pathlib.Path(sys.argv[1]).resolve()
    build_dir = pathlib.Path(sys.argv[2]).resolve()
    clangxx = sys.argv[3]
    only = re.compile(sys.argv[4]) if len(sys.argv) == 5 else None
    if shutil.which(clangxx) is None:
        print(f"{clangxx} not found: install clang (deploy/install-deps.sh does)", file=sys.stderr)
        return 1

    failures = []
    if not canary_fails(clangxx):
        failures.append("a guarded member written without its lock compiled: "
                        "the thread-safety flags check nothing")
    for folder in SOURCE_FOLDERS:
        for path in sorted((source_dir / folder).rglob("*")):
            if path.suffix not in (".cc", ".h") or not path.is_file():
                continue
            for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                if UNSEEN_LOCKS.search(line.split("//")[0]):
                    failures.append(f"{path.relative_to(source_dir)}:{number}: a lock the "
                                    f"thread-safety analysis cannot see (use absl::Mutex): "
                                    f"{line.strip()}")

    commands = build_dir / "compile_commands.json"
    if not commands.is_file():
        print(f"{commands} is missing (configure with CMAKE_EXPORT_COMPILE_COMMANDS)",
              file=sys.stderr)
        return 1
    entries = []
    seen = set()
    for entry in json.loads(commands.read_text()):
        path = pathlib.Path(entry["file"]).resolve()
        if source_dir not in path.parents or build_dir in path.parents or path in seen:
            continue
        seen.add(path)
        if only is not None and not only.search(str(path)):
            continue
        if holds_lock(source_dir, path):
            entries.append(entry)
    if not entries:
        failures.append("no translation unit holds a lock: the selection is broken")

    jobs = max(1, min(len(entries), os.cpu_count() or 1))
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        for file, code, stderr in pool.map(lambda e: check(e, clangxx), entries):
            if code != 0:
                failures.append(f"{file}: clang -Wthread-safety failed (exit {code}):\n{stderr}")
    for failure in failures:
        print(failure)
    print(f"thread safety: {len(entries)} translation units checked with {clangxx}, "
          f"{len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
