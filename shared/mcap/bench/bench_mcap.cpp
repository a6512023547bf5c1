// bench-mcap: what the recording's safety costs, beside the unsafe way, same run, same disk.
//  1. Writing a recording of 10 kB messages with a flush every 1 MiB (about one second of the
//     demo's 0.4 MiB/s): with fsync at each flush (what the gateway does: a power loss loses
//     one flush period) beside without (the OS writes when it likes: seconds to minutes lost).
//     Throughput, and fsync p50 / p99 per flush.
//  2. Reading it for a replay: the reader's index (location per message, one chunk in memory)
//     beside the whole file read into memory, as the console's replay did; memory used.
// Figures only; no pass/fail.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "triton/mcap/mcap.hpp"

using namespace triton;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Resident memory of this process now, MiB (/proc/self/statm).
double rss_mib() {
  std::ifstream in("/proc/self/statm");
  long pages = 0, resident = 0;
  in >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE)) / 1048576.0;
}

struct WriteFigures {
  double mib_per_s;
  double flush_p50_ms, flush_p99_ms;
};

WriteFigures write_recording(const std::string& path, bool sync, std::size_t mib) {
  mcap::Writer::Options o;
  o.sync = sync;
  mcap::Writer w(path, o);
  const auto ch = w.add_channel("tlm.camera", 0);
  const std::string payload(10000, 'x');
  const std::size_t per_flush = (1 << 20) / payload.size();
  const std::size_t n = mib * (1 << 20) / payload.size();
  std::vector<double> flush_ms;
  const auto t0 = Clock::now();
  for (std::size_t i = 0; i < n; ++i) {
    w.write(ch, 1000000000ULL * (i + 1) / per_flush, 0, payload);
    if (i % per_flush == per_flush - 1) {
      const auto f0 = Clock::now();
      w.flush();
      flush_ms.push_back(seconds_since(f0) * 1e3);
    }
  }
  w.close();
  const double s = seconds_since(t0);
  std::sort(flush_ms.begin(), flush_ms.end());
  return {static_cast<double>(mib) / s, flush_ms[flush_ms.size() / 2],
          flush_ms[std::min(flush_ms.size() - 1, flush_ms.size() * 99 / 100)]};
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir = "/tmp";
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--dir")
      dir = argv[i + 1];
  }
  const std::size_t mib = 64;
  const std::string path = dir + "/bench-mcap-" + std::to_string(::getpid()) + ".mcap";
  std::printf("recording %zu MiB of 10 kB messages, a flush every 1 MiB, in %s\n", mib,
              dir.c_str());
  // Alternated, best of two each: the first run also warms the page cache.
  auto best = [](const WriteFigures& a, const WriteFigures& b) {
    return a.mib_per_s >= b.mib_per_s ? a : b;
  };
  auto unsafe = write_recording(path, false, mib);
  auto safe = write_recording(path, true, mib);
  unsafe = best(unsafe, write_recording(path, false, mib));
  safe = best(safe, write_recording(path, true, mib));
  std::printf("  write, fsync at each flush: %7.1f MiB/s, flush p50 %6.2f ms, p99 %6.2f ms\n",
              safe.mib_per_s, safe.flush_p50_ms, safe.flush_p99_ms);
  std::printf("  write, no fsync (baseline): %7.1f MiB/s, flush p50 %6.2f ms, p99 %6.2f ms\n",
              unsafe.mib_per_s, unsafe.flush_p50_ms, unsafe.flush_p99_ms);
  std::printf(
      "  ratio fsync / baseline throughput: %.2f; at the demo's 0.4 MiB/s the fsync "
      "takes %.1f %% of each 1 s flush period\n",
      safe.mib_per_s / unsafe.mib_per_s, 100.0 * safe.flush_p50_ms / 1000.0);

  const double base = rss_mib();
  std::size_t messages = 0;
  double indexed = 0;
  {
    mcap::Reader r(path);
    std::vector<std::pair<std::uint64_t, mcap::Location>> index;
    mcap::Message m;
    mcap::Location at;
    while (r.next(&m, &at))
      index.emplace_back(m.log_time_ns, at);
    messages = index.size();
    indexed = rss_mib() - base;
  }
  double whole = 0;
  {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string file = ss.str();
    whole = rss_mib() - base;
    if (file.empty())
      return 1;
  }
  std::printf(
      "replay of it (%zu messages): index from disk %.1f MiB of memory; whole file in "
      "memory (baseline) %.1f MiB; ratio %.3f\n",
      messages, indexed, whole, indexed / whole);
  std::remove(path.c_str());
  return 0;
}
