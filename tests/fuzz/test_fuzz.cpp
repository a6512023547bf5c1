// The fuzz suite in ctest: each target's corpus (tests/fuzz/corpus/<target>/ and its seeds made
// in code), then a bounded run of seeded mutations (TRITON_FUZZ_RUNS per target, 20000 by
// default), inputs that reach a new outcome joining the pool. A target's invariant broken or
// an exception it does not document fails the test, names the input and writes it beside the
// test's temporary files for replay (`fuzz-<target> FILE` in a libFuzzer build, docs/fuzzing.md).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "mutator.hpp"
#include "targets.hpp"
#include "triton_test_paths.hpp"

using namespace triton;

namespace {

std::vector<std::string> corpus_files(const std::string& target) {
  std::vector<std::string> out;
  const std::filesystem::path dir =
      std::filesystem::path(test::source_dir()) / "tests" / "fuzz" / "corpus" / target;
  if (!std::filesystem::is_directory(dir))
    return out;
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& p : files) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    out.push_back(ss.str());
  }
  return out;
}

std::string hex_head(const std::string& s) {
  std::string out;
  char b[4];
  for (std::size_t i = 0; i < s.size() && i < 48; ++i) {
    std::snprintf(b, sizeof b, "%02x", static_cast<unsigned char>(s[i]));
    out += b;
  }
  return out + (s.size() > 48 ? "..." : "");
}

std::size_t runs_per_target() {
  const char* env = std::getenv("TRITON_FUZZ_RUNS");
  return env != nullptr ? static_cast<std::size_t>(std::strtoul(env, nullptr, 10)) : 20000;
}

class Fuzz : public testing::TestWithParam<std::string> {};

TEST_P(Fuzz, CorpusAndSeededMutationsKeepEveryInvariant) {
  const auto* t = fuzz::find_target(GetParam());
  ASSERT_NE(t, nullptr);
  fuzz::quiet_libraries();
  std::vector<std::string> pool = corpus_files(t->name);
  const std::size_t files = pool.size();
  for (auto& s : t->seeds())
    pool.push_back(std::move(s));
  ASSERT_FALSE(pool.empty());
  std::map<std::string, std::size_t> outcomes;
  std::size_t executions = 0;
  auto run = [&](std::string input) {
    if (input.size() > t->max_size)
      input.resize(t->max_size);
    ++executions;
    try {
      const std::string outcome =
          t->run(reinterpret_cast<const std::uint8_t*>(input.data()), input.size());
      if (outcomes[outcome]++ == 0 && pool.size() < 512)
        pool.push_back(input);  // a new outcome: mutate from here too
      return true;
    } catch (const std::exception& e) {
      const std::string file = testing::TempDir() + "/fuzz-" + t->name + "-failure.bin";
      std::ofstream(file, std::ios::binary) << input;
      ADD_FAILURE() << t->name << ": " << e.what() << "\ninput (" << input.size()
                    << " bytes, written to " << file << "): " << hex_head(input);
      return false;
    }
  };
  const std::size_t initial = pool.size();
  for (std::size_t i = 0; i < initial; ++i)
    ASSERT_TRUE(run(pool[i])) << "a corpus entry fails";
  fuzz::Mutator mutator(0x7217'0000ULL + std::hash<std::string>{}(t->name));
  const std::size_t runs = runs_per_target();
  for (std::size_t i = 0; i < runs; ++i) {
    const std::string& from = pool[i % pool.size()];
    if (!run(mutator.mutate(from, pool, t->max_size)))
      break;
  }
  std::ostringstream summary;
  summary << "fuzz " << t->name << ": " << executions << " executions (" << files
          << " corpus files, " << initial - files << " seeds), " << outcomes.size() << " outcomes:";
  for (const auto& [o, n] : outcomes)
    summary << "\n  " << n << "  " << o;
  std::cout << summary.str() << std::endl;
  RecordProperty("executions", static_cast<int>(executions));
  // Both sides of the decoder were reached: something taken, something refused.
  EXPECT_GE(outcomes.size(), 2U) << summary.str();
}

std::vector<std::string> target_names() {
  std::vector<std::string> out;
  for (const auto& t : fuzz::targets())
    out.push_back(t.name);
  return out;
}

INSTANTIATE_TEST_SUITE_P(Targets, Fuzz, testing::ValuesIn(target_names()),
                         [](const testing::TestParamInfo<std::string>& p) { return p.param; });

}  // namespace
