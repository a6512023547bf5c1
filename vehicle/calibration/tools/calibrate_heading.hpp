// triton-calibrate heading (calibrate_heading.cpp): its options and its run.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "triton/calibration/calibration_files.hpp"

namespace triton::calibrate_tool {

struct HeadingOptions {
  std::string config, nav, mount, recording, out;
  std::string date = triton::calibration::today_iso();
  bool json = false;
};

// Adds the `heading` subcommand, its options written into *o.
void add_heading_subcommand(CLI::App& app, HeadingOptions* o);
// Exit status 0; throws (the caller exits 2) on bad input, writing nothing.
int run_heading(const HeadingOptions& o);

}  // namespace triton::calibrate_tool
