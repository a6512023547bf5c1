// Clean shutdown on SIGINT/SIGTERM: handlers set a flag that loops poll.
#pragma once

namespace triton {

// Install handlers for SIGINT and SIGTERM (idempotent). SIGPIPE and SIGXFSZ are ignored.
void install_shutdown_handlers();
// True once SIGINT or SIGTERM arrived (or request_shutdown was called).
bool shutdown_requested();
void request_shutdown();
// The signal number that asked for shutdown, or 0.
int shutdown_signal();

}  // namespace triton
