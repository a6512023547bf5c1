// One fuzz target (TRITON_FUZZ_TARGET) as a libFuzzer program: coverage-guided, under ASan and
// UBSan (the TRITON_LIBFUZZER build instruments the whole project). A broken invariant aborts
// with its reason; an exception the target does not document escapes and aborts too.
#include <cstdio>
#include <cstdlib>

#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const triton::fuzz::Target* target = triton::fuzz::find_target(TRITON_FUZZ_TARGET);
  if (target == nullptr)
    std::abort();
  static const bool quiet = (triton::fuzz::quiet_libraries(), true);
  (void)quiet;
  if (size > target->max_size)
    return -1;  // not added to the corpus
  try {
    target->run(data, size);
  } catch (const triton::fuzz::Violation& v) {
    std::fprintf(stderr, "fuzz %s: %s\n", TRITON_FUZZ_TARGET, v.what());
    std::abort();
  }
  return 0;
}
