#!/usr/bin/env python3
"""Fails when a file includes a header of a tier its CMake target does not
depend on (docs/architecture.md draws the same arrows).

Each folder is one tier; ALLOWED lists the tiers a folder's files may
include (its own tier is always allowed). Generated protobuf headers
("crirl/v1/...") count as the tier "proto". Also checks that the CR-IRL
math and its lower tiers use no gRPC, protobuf, logging or threads.

Usage: layering_test.py SOURCE_DIR
"""
import pathlib
import re
import sys

# crirl_core's folders (one target, five tiers inside it): base <- linalg,
# finite <- steps <- continuous; the finite driver at core/ (crirl.h) sees
# all but continuous. Continuous code includes no finite-only header.
CORE_MATH = ["core", "core/base", "core/linalg", "core/finite", "core/steps", "core/continuous"]
CORE_TIERS = CORE_MATH + ["core/envs", "core/baselines", "core/eval", "core/experiments",
                          "core/formats", "core/figures"]
ALLOWED = {
    "core/base": [],
    "core/linalg": ["core/base"],
    "core/finite": ["core/base"],
    "core/steps": ["core/base", "core/linalg", "core/finite"],
    "core/continuous": ["core/base", "core/linalg", "core/steps"],
    "core": ["core/base", "core/linalg", "core/finite", "core/steps"],
    "core/envs": CORE_MATH,
    "core/baselines": CORE_MATH,
    "core/eval": CORE_MATH + ["core/envs"],
    "core/experiments": CORE_MATH + ["core/envs", "core/baselines", "core/eval"],
    "core/formats": CORE_MATH,
    "core/figures": CORE_MATH + ["core/envs", "core/formats"],
    "proto/convert": CORE_MATH + ["core/formats", "proto"],
    "server/jobs": CORE_MATH + ["proto", "proto/convert"],
    "server/service": CORE_MATH + ["proto", "proto/convert", "server/jobs"],
    "server/metrics": CORE_MATH + ["proto", "server/jobs", "server/service"],
    # The web view talks to the service through gRPC only (no service header).
    "server/http": CORE_MATH + ["core/formats", "core/figures", "proto", "proto/convert"],
    "server": CORE_MATH + ["proto", "server/jobs", "server/service", "server/metrics",
                           "server/http"],
    "client/lib": CORE_MATH + ["proto", "proto/convert"],
    "client/cli": CORE_TIERS + ["proto", "proto/convert", "client/lib"],
    "client/examples": CORE_MATH + ["core/envs", "proto", "client/lib"],
    "bench": CORE_TIERS + ["proto", "server/jobs"],
}
# System headers that the core tiers must not use (STYLE.md: core is math).
CORE_FORBIDDEN = re.compile(r"#include\s*[<\"](grpcpp/|grpc/|google/protobuf/|spdlog/|thread>)")
# The core files allowed a thread: abandonable_call.cc runs an uninterruptible library call
# (the ECO-R projector's sparse LU, an SVD, a DSDP solve, a kNN tree build) so that a cancel
# returns at once; the reason is at the top of core/base/abandonable_call.h.
# core/base/thread_executor.cc is the thread pool a caller (crirl_server,
# crirl solve) may hand the bootstrap; the solvers never start it themselves.
CORE_THREAD_EXCEPTIONS = {"core/base/abandonable_call.cc", "core/base/thread_executor.cc"}
INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"', re.M)


PROJECT_ROOTS = ("core/", "proto/", "server/", "client/", "tests/", "bench/")


def tier_of_header(path):
    """The tier of a project header, or None for an external one."""
    if path.startswith("crirl/v1/"):
        return "proto"
    if not path.startswith(PROJECT_ROOTS):
        return None
    return str(pathlib.PurePosixPath(path).parent)


def check(root):
    """The list of violations under `root`, and how many files were read."""
    failures = []
    checked = 0
    for folder, allowed in ALLOWED.items():
        for f in sorted((root / folder).glob("*")):
            if f.suffix not in (".h", ".cc") or not f.is_file():
                continue
            checked += 1
            text = f.read_text()
            rel = f.relative_to(root)
            for header in INCLUDE.findall(text):
                tier = tier_of_header(header)
                if tier is None or tier == folder:
                    continue
                if tier not in allowed:
                    failures.append(f"{rel}: includes \"{header}\" (tier {tier}), "
                                    f"but {folder} may include only {sorted(allowed)}")
            if folder in CORE_TIERS:
                m = CORE_FORBIDDEN.search(text)
                if m and m.group(0).endswith("thread>") and str(rel) in CORE_THREAD_EXCEPTIONS:
                    m = None
                if m:
                    failures.append(f"{rel}: {m.group(0)}: the core tiers use no gRPC, "
                                    "protobuf, logging or threads")
    return failures, checked


def self_test():
    """The checker must catch an upward include and gRPC in the math."""
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        root = pathlib.Path(tmp)
        (root / "core" / "continuous").mkdir(parents=True)
        (root / "core" / "bad.cc").write_text('#include "core/envs/taxi.h"\n#include <grpcpp/grpcpp.h>\n')
        (root / "core" / "good.cc").write_text('#include "core/base/types.h"\n#include "absl/status/status.h"\n')
        (root / "core" / "continuous" / "bad.h").write_text('#include "core/finite/visited_pairs.h"\n')
        (root / "core" / "continuous" / "good.h").write_text('#include "core/steps/summary.h"\n')
        failures, checked = check(root)
        return checked == 4 and len(failures) == 3 and all("bad." in f for f in failures)


def main():
    if not self_test():
        print("FAIL self-test: the checker missed a planted violation")
        print("0 passed, 1 failed")
        return 1
    failures, checked = check(pathlib.Path(sys.argv[1]))
    for line in failures:
        print("FAIL", line)
    print(f"layering: {checked} files checked, self-test passed")
    print(f"{0 if failures else 1} passed, {1 if failures else 0} failed")
    return 1 if failures else 0



if __name__ == "__main__":
    sys.exit(main())
