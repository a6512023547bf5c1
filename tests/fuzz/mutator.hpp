// A seeded, bounded mutator for the fuzz suite: libFuzzer's basic mutations (bit flips, byte
// sets, inserts, erases, duplicated ranges, truncation, interesting values, splices of two
// corpus entries) without coverage feedback, so it runs in the default g++ build as a ctest
// and is the same sequence on every machine.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace triton::fuzz {

class Mutator {
 public:
  explicit Mutator(std::uint64_t seed) : rng_(seed) {}
  // A mutation of `in` (1 to 4 edits), at most max_size bytes; may splice in a corpus entry.
  std::string mutate(const std::string& in, const std::vector<std::string>& corpus,
                     std::size_t max_size);

 private:
  std::size_t below(std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(rng_() % n); }
  std::mt19937_64 rng_;
};

}  // namespace triton::fuzz
