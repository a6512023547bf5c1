// The fuzz targets: every decoder that meets bytes from outside the process, each wrapped so
// that it checks what must hold whatever the input (a decoded message reads back the same, a
// refusal is one of the documented errors, counters agree with return values). A target
// returns a short label of what the input led to (for the suite's outcome counts) and throws
// Violation when something that must hold did not; any other exception escaping is a bug too.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace triton::fuzz {

struct Violation : std::logic_error {
  using std::logic_error::logic_error;
};

struct Target {
  const char* name;
  std::size_t max_size;  // inputs are cut to this, bytes
  std::string (*run)(const std::uint8_t* data, std::size_t size);
  // Valid inputs made in code (beside the files of tests/fuzz/corpus/<name>/).
  std::vector<std::string> (*seeds)();
};

const std::vector<Target>& targets();
// Silence the libraries' own logging of bad input (protobuf's "invalid UTF-8" lines): the
// drivers count outcomes instead.
void quiet_libraries();
const Target* find_target(const std::string& name);

}  // namespace triton::fuzz
