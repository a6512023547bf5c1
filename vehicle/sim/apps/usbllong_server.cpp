#include "usbllong_server.hpp"

#include <cmath>
#include <cstdio>

#include "triton/tcp.hpp"

namespace triton::sim {

std::string usbllong_line(const hw::UsblFix& fix, double current_time_s,
                          const config::SimVec3& head_w_m, double sound_speed_mps) {
  const double n = fix.p_w_m().x() - head_w_m.x();
  const double e = fix.p_w_m().y() - head_w_m.y();
  const double u = -(fix.p_w_m().z() - head_w_m.z());
  const double range = std::sqrt(n * n + e * e + u * u);
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "USBLLONG,%.3f,%.3f,%u,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,0.00,0.00,0.00,%.6f,-50,200,"
                "%.3f",
                current_time_s, fix.header().stamp_s(), fix.transponder_id(), e, n, u, e, n, u,
                range / sound_speed_mps, fix.sigma_m());
  return buf;
}

UsbllongServer::UsbllongServer(const std::string& endpoint, const config::SimVec3& head_w_m,
                               double sound_speed_mps)
    : head_(head_w_m), sound_speed_mps_(sound_speed_mps) {
  if (!endpoint.empty())
    listen_fd_ = tcp::listen(endpoint);
}

UsbllongServer::~UsbllongServer() {
  for (int fd : clients_)
    tcp::close(fd);
  tcp::close(listen_fd_);
}

void UsbllongServer::publish(const std::vector<hw::UsblFix>& fixes, double now_s) {
  if (listen_fd_ < 0)
    return;
  for (int fd; (fd = tcp::accept(listen_fd_)) >= 0;)
    clients_.push_back(fd);
  for (const auto& f : fixes) {
    const std::string line = usbllong_line(f, now_s, head_, sound_speed_mps_) + "\r\n";
    ++lines_;
    for (auto it = clients_.begin(); it != clients_.end();) {
      if (tcp::write_all(*it, line, 100)) {
        ++it;
      } else {
        tcp::close(*it);
        it = clients_.erase(it);
      }
    }
  }
}

}  // namespace triton::sim
