#include "triton/shutdown.hpp"

#include <csignal>

namespace triton {
namespace {
volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_signal(int sig) {
  g_signal = sig;
}
}  // namespace

void install_shutdown_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: blocking calls return with EINTR
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  // A file over the size limit (RLIMIT_FSIZE) fails its write with EFBIG, as a full disk
  // fails with ENOSPC, and the writer handles it, instead of the process being killed.
  std::signal(SIGXFSZ, SIG_IGN);
}

bool shutdown_requested() {
  return g_signal != 0;
}
void request_shutdown() {
  g_signal = SIGTERM;
}
int shutdown_signal() {
  return g_signal;
}

}  // namespace triton
