// The control run of deploy/tsan.sh, before the test binaries:
//   tsan-probe locked  two threads add to a counter under an absl::Mutex; a
//                      clean exit shows that the instrumented abseil is the
//                      one loaded (Debian's would make this a "race").
//   tsan-probe racy    the same without the lock; TSan must report it (exit
//                      66) with deploy/tsan.supp in force.
#include <cstdio>
#include <cstring>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace {

absl::Mutex mu;
int locked_count ABSL_GUARDED_BY(mu) = 0;
int racy_count = 0;

void AddLocked() {
  for (int i = 0; i < 10000; ++i) {
    absl::MutexLock lock(&mu);
    ++locked_count;
  }
}

void AddRacy() {
  for (int i = 0; i < 10000; ++i) ++racy_count;
}

}  // namespace

int main(int argc, char** argv) {
  const bool racy = argc > 1 && std::strcmp(argv[1], "racy") == 0;
  std::thread a(racy ? AddRacy : AddLocked);
  std::thread b(racy ? AddRacy : AddLocked);
  a.join();
  b.join();
  if (racy) return 0;  // TSan's exit code decides
  absl::MutexLock lock(&mu);
  if (locked_count != 20000) {
    std::fprintf(stderr, "tsan-probe: counted %d, expected 20000\n", locked_count);
    return 1;
  }
  return 0;
}
