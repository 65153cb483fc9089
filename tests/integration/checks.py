"""The pass / fail tally the Python integration tests share.

check(name, ok, detail) counts a result and prints "FAIL name: detail" for a
failure; finish() prints "N passed, M failed" and exits non-zero on any
failure.
"""
import sys

passed = 0
failed = 0


def check(name, ok, detail=""):
    global passed, failed
    if ok:
        passed += 1
    else:
        failed += 1
        print(f"FAIL {name}: {detail}")
    return ok


def finish():
    print(f"{passed} passed, {failed} failed")
    sys.exit(0 if failed == 0 else 1)
