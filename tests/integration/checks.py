"""The pass / fail tally the Python integration tests share.

check(name, ok, detail) counts a result and prints "FAIL name: detail" for a
failure; finish() prints "N passed, M failed" and exits non-zero on any
failure; run(main) runs a test's main() and then finish(), counting an RPC
error or exception that escapes main() as a failure.
"""
import sys
import traceback

import grpc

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


def run(main):
    try:
        main()
    except grpc.RpcError as e:
        check("rpc", False, f"{e.code()}: {e.details()}")
    except Exception as e:  # noqa: BLE001
        traceback.print_exc()
        check("exception", False, repr(e))
    finish()
