// The console's views. Each reads the ConsoleModel and repaints on its
// signals (plots at most plot_rate_hz). Commands go through a CommandSink so
// the views do not own sockets.
// One header per view under triton/ground/views/; this one includes them all.
#pragma once

#include "triton/ground/views/arm_plane.hpp"
#include "triton/ground/views/arm_view.hpp"
#include "triton/ground/views/camera_image.hpp"
#include "triton/ground/views/camera_view.hpp"
#include "triton/ground/views/common.hpp"
#include "triton/ground/views/events_view.hpp"
#include "triton/ground/views/links_view.hpp"
#include "triton/ground/views/mission_view.hpp"
#include "triton/ground/views/panel_plane.hpp"
#include "triton/ground/views/panel_view.hpp"
#include "triton/ground/views/time_plot.hpp"
