#include "usbllong_server.hpp"

#include "triton/acoustic/usbl.hpp"
#include "triton/tcp.hpp"

namespace triton::sim {

UsbllongServer::UsbllongServer(const std::string& endpoint, const config::SimVec3& head_w_m,
                               double sound_speed_mps)
    : sound_speed_mps_(sound_speed_mps) {
  head_.set_head_n_m(head_w_m.x());
  head_.set_head_e_m(head_w_m.y());
  head_.set_head_d_m(head_w_m.z());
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
    const std::string line = acoustic::format_usbllong(f, now_s, head_, sound_speed_mps_) + "\r\n";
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
