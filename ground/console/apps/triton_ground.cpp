// triton-ground: the Qt supervisor console. See --help and docs/console.md.
#include <QApplication>
#include <QTimer>

#include <algorithm>

#include <cstdlib>
#include <cstring>
#include <iostream>

#include "triton/clock.hpp"
#include "triton/config/ground.pb.h"
#include "triton/ground/console.hpp"
#include "triton/node.hpp"

namespace {

constexpr const char* kUsage =
    R"(usage: triton-ground [--config FILE] [--set FIELD=VALUE]... [OPTIONS]

The Qt supervisor console. It subscribes to the gateway's telemetry and sends
commands to its command socket. Config schema: proto/triton/config/ground.proto
(triton.config.GroundConfig), e.g.
  --set gateway_telemetry_connect=tcp://127.0.0.1:5700
  --set gateway_command_connect=tcp://127.0.0.1:5701 --set issuer=alice

options:
  --screenshot DIR        render every view to DIR/console-<view>.png and exit
                          (no display needed: the offscreen platform is used)
  --screenshot-wait S     with --screenshot: collect telemetry for S seconds first (default 3)
  --replay FILE           play an MCAP recording of the gateway (triton-gateway --record FILE)
                          through the views instead of connecting; with --screenshot the
                          views show the state at the end of the recording (or at --replay-at)
  --replay-at S           with --replay --screenshot: s from the start of the recording
  --screenshot-small      with --screenshot: 1100 px wide (docs/images)
  --view NAME             the view shown first: mission (default), panel, arm, cameras,
                          links or events
)";

}  // namespace

int main(int argc, char** argv) {
  // The offscreen platform for screenshots, before Qt looks for a display.
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--screenshot", 12) == 0 && std::getenv("QT_QPA_PLATFORM") == nullptr)
      setenv("QT_QPA_PLATFORM", "offscreen", 1);
  }
  return triton::node_main(
      argc, argv, "triton-ground", kUsage,
      [&](const triton::NodeArgs& args) {
        using namespace triton;
        config::GroundConfig cfg;
        load_node_config(args, &cfg);
        std::string shot_dir;
        std::string wait_text = "3";
        std::string replay_path, replay_at_text;
        has_flag(args, "--replay", &replay_path);
        const bool replay_at = has_flag(args, "--replay-at", &replay_at_text);
        std::string view = "mission";
        has_flag(args, "--view", &view);
        const auto names = ground::MainWindow::view_names();
        const auto view_it = std::find(names.begin(), names.end(), view);
        if (view_it == names.end())
          throw config::ConfigError("--view: unknown view '" + view + "'");
        const bool shot = has_flag(args, "--screenshot", &shot_dir);
        const bool small = has_flag(args, "--screenshot-small");
        has_flag(args, "--screenshot-wait", &wait_text);
        for (const auto& f : args.flags) {
          if (f.rfind("--screenshot=", 0) != 0 && f.rfind("--screenshot-wait=", 0) != 0 &&
              f.rfind("--replay=", 0) != 0 && f.rfind("--replay-at=", 0) != 0 &&
              f.rfind("--view=", 0) != 0 && f != "--screenshot-small")
            throw config::ConfigError("unknown option '" + f + "' (see --help)");
        }
        if (!args.positional.empty())
          throw config::ConfigError("unexpected argument '" + args.positional[0] + "'");
        if (shot && shot_dir.empty())
          throw config::ConfigError("--screenshot needs a directory");
        auto number = [](const std::string& flag, const std::string& text) {
          try {
            return std::stod(text);
          } catch (const std::exception&) {
            throw config::ConfigError(flag + ": '" + text + "' is not a number");
          }
        };
        const double wait_s = number("--screenshot-wait", wait_text);
        const double at_s = replay_at ? number("--replay-at", replay_at_text) : 0;

        int qargc = 1;
        char* qargv[] = {argv[0], nullptr};
        QApplication app(qargc, qargv);
        ground::Console console(cfg, replay_path);
        if (auto* link = console.link())
          for (const auto& line : link->security_log())
            std::cerr << "triton-ground: " << line << std::endl;
        if (auto* r = console.replay()) {
          std::cerr << "triton-ground: replay of " << replay_path << ": " << r->messages()
                    << " messages, " << (r->end_s() - r->start_s()) << " s"
                    << (r->complete() ? "" : " (file cut: read to its last complete chunk)")
                    << std::endl;
        }
        auto& window = console.window();
        window.tabs()->setCurrentIndex(static_cast<int>(view_it - names.begin()));
        if (shot) {
          if (auto* r = console.replay())
            r->seek(replay_at ? r->start_s() + at_s : r->end_s());
          const int wait_ms = console.replay() ? 0 : static_cast<int>(wait_s * 1000);
          QTimer::singleShot(wait_ms, &app, [&] {
            if (!console.replay())
              console.model().tick(console.now_s());
            for (const auto& f : window.screenshots(shot_dir, small))
              std::cout << f << "\n";
            std::cout.flush();
            app.quit();
          });
          window.show();
          return app.exec();
        }
        window.show();
        return app.exec();
      },
      {"--screenshot", "--screenshot-wait", "--replay", "--replay-at", "--view"});
}
