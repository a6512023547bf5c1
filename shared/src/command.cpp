#include "triton/msg/command.hpp"

#include <unistd.h>

#include <chrono>
#include <sstream>

#include "triton/clock.hpp"
#include "triton/msg/connections.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/msg/topics.hpp"

namespace triton::msg {
namespace {

std::string_view view(const zmq::message_t& m) {
  return {static_cast<const char*>(m.data()), m.size()};
}

}  // namespace

bool is_final(cmd::Result r) {
  return r != cmd::RESULT_IN_PROGRESS;
}

std::string result_name(cmd::Result r) {
  std::string n = cmd::Result_Name(r);
  const std::string prefix = "RESULT_";
  if (n.rfind(prefix, 0) == 0)
    n = n.substr(prefix.size());
  return n.empty() ? "UNKNOWN" : n;
}

cmd::Ack ack_for(const cmd::Command& c, cmd::Result result, const std::string& reason,
                 double stamp_s, std::string_view source) {
  cmd::Ack a;
  a.mutable_header()->set_stamp_s(stamp_s);
  a.mutable_header()->set_source(std::string(source));
  a.set_command_id(c.command_id());
  a.set_sequence(c.sequence());
  a.set_issuer(c.issuer());
  a.set_result(result);
  a.set_reason(reason);
  return a;
}

std::string action_name(const cmd::Command& c) {
  if (c.action_case() == cmd::Command::ACTION_NOT_SET)
    return "unknown";
  const auto* f =
      cmd::Command::GetDescriptor()->FindFieldByNumber(static_cast<int>(c.action_case()));
  return f != nullptr ? f->name() : "unknown";
}

std::string check_command_frames(const std::vector<zmq::message_t>& f, std::size_t count,
                                 cmd::Command* c) {
  c->Clear();
  if (count != 3)
    return "a command is 2 frames (kind \"cmd\", payload), got " + std::to_string(count - 1);
  if (view(f[1]) != kinds::kCommand) {
    std::string kind(view(f[1]).substr(0, 32));
    for (char& ch : kind)
      ch = (ch >= 0x20 && ch < 0x7f) ? ch : '?';
    return "frame kind \"" + kind + "\" is not \"cmd\"";
  }
  if (!c->ParseFromArray(f[2].data(), static_cast<int>(f[2].size())))
    return "payload (" + std::to_string(f[2].size()) + " bytes) is not a triton.cmd.Command";
  if (c->command_id().empty())
    return "command_id is empty";
  return "";
}

cmd::Ack malformed_command_ack(const cmd::Command& parsed, const std::string& why, double stamp_s,
                               std::string_view source) {
  return ack_for(parsed, cmd::RESULT_DENIED, "malformed command: " + why, stamp_s, source);
}

CommandServer::CommandServer(zmq::context_t& ctx, const std::string& endpoint,
                             std::string responder)
    : socket_(ctx, zmq::socket_type::router), responder_(std::move(responder)) {
  apply_common_options(socket_);
  socket_.set(zmq::sockopt::router_mandatory, true);
  socket_.bind(endpoint);
}

std::optional<CommandServer::Request> CommandServer::receive() {
  zmq::message_t first;
  std::vector<zmq::message_t> f;  // [identity][kind][payload]
  while (socket_.recv(first, zmq::recv_flags::dontwait)) {
    std::size_t count = 0;
    read_frames(socket_, std::move(first), 3, &f, &count);
    Request r;
    r.identity = std::string(view(f[0]));
    const std::string why = check_command_frames(f, count, &r.command);
    if (!why.empty()) {
      ++malformed_;
      // The sender learns at once what was wrong instead of waiting for its own timeout.
      reply(r.identity, malformed_command_ack(r.command, why, WallClock().now_s(), responder_));
      continue;
    }
    r.payload = std::string(view(f[2]));
    return r;
  }
  return std::nullopt;
}

bool CommandServer::reply(const std::string& identity, const cmd::Ack& ack) {
  const std::string payload = ack.SerializeAsString();
  try {
    if (!socket_.send(zmq::buffer(identity), zmq::send_flags::sndmore | zmq::send_flags::dontwait))
      return false;
    socket_.send(zmq::buffer(kinds::kAck.data(), kinds::kAck.size()), zmq::send_flags::sndmore);
    socket_.send(zmq::buffer(payload), zmq::send_flags::none);
  } catch (const zmq::error_t& e) {
    if (e.num() == EHOSTUNREACH)
      return false;  // sender has gone
    throw;
  }
  return true;
}

std::string CommandServer::endpoint() const {
  return socket_.get(zmq::sockopt::last_endpoint);
}

CommandClient::CommandClient(zmq::context_t& ctx, const std::string& endpoint, std::string issuer,
                             bool immediate)
    : socket_(ctx, zmq::socket_type::dealer), issuer_(std::move(issuer)) {
  apply_common_options(socket_);
  if (immediate) {
    socket_.set(zmq::sockopt::immediate, true);
    monitor_ = std::make_unique<SocketMonitor>(
        ctx, socket_, ZMQ_EVENT_HANDSHAKE_SUCCEEDED | ZMQ_EVENT_DISCONNECTED);
  }
  socket_.connect(endpoint);
  std::ostringstream os;
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count();
  os << issuer_ << "-" << ::getpid() << "-" << std::hex << ns << "-";
  id_prefix_ = os.str();
}

CommandClient::~CommandClient() {
  // The C call: a destructor must not throw (the socket closes whatever it returns).
  const int zero = 0;
  zmq_setsockopt(socket_.handle(), ZMQ_LINGER, &zero, sizeof zero);
}

bool CommandClient::connected() {
  if (!monitor_)
    return true;
  monitor_->drain([this](std::uint16_t id, std::uint32_t) {
    if (id == ZMQ_EVENT_HANDSHAKE_SUCCEEDED)
      ++peers_;
    else if (id == ZMQ_EVENT_DISCONNECTED && peers_ > 0)
      --peers_;
  });
  return peers_ > 0;
}

bool CommandClient::await_connected(bool want, std::chrono::milliseconds timeout) {
  const double deadline = monotonic_s() + static_cast<double>(timeout.count()) / 1000.0;
  while (connected() != want) {
    const double left_ms = (deadline - monotonic_s()) * 1000.0;
    if (left_ms <= 0 || !monitor_)
      return false;
    zmq::pollitem_t item{monitor_->events_socket().handle(), 0, ZMQ_POLLIN, 0};
    zmq::poll(&item, 1, std::chrono::milliseconds(static_cast<long>(left_ms) + 1));
  }
  return true;
}

cmd::Command CommandClient::make(double issued_s) {
  cmd::Command c;
  ++sequence_;
  c.set_command_id(id_prefix_ + std::to_string(sequence_));
  c.set_sequence(sequence_);
  c.set_issuer(issuer_);
  c.set_issued_s(issued_s);
  return c;
}

bool CommandClient::send(const cmd::Command& c) {
  return send_payload(c.SerializeAsString());
}

bool send_command_frames(zmq::socket_t& dealer, const std::string& payload) {
  if (!dealer.send(zmq::buffer(kinds::kCommand.data(), kinds::kCommand.size()),
                   zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
    return false;
  }
  dealer.send(zmq::buffer(payload), zmq::send_flags::none);
  return true;
}

bool CommandClient::send_payload(const std::string& payload) {
  return send_command_frames(socket_, payload);
}

std::optional<cmd::Ack> CommandClient::receive(std::chrono::milliseconds timeout) {
  const double deadline = monotonic_s() + static_cast<double>(timeout.count()) / 1000.0;
  std::vector<zmq::message_t> f;  // [kind][payload]
  while (true) {
    zmq::message_t first;
    if (!socket_.recv(first, zmq::recv_flags::dontwait)) {  // nothing waiting: poll
      const double left_ms = (deadline - monotonic_s()) * 1000.0;
      if (left_ms <= 0)
        return std::nullopt;
      zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
      zmq::poll(&item, 1, std::chrono::milliseconds(static_cast<long>(left_ms)));
      if ((item.revents & ZMQ_POLLIN) == 0)
        return std::nullopt;
      (void)socket_.recv(first, zmq::recv_flags::none);
    }
    cmd::Ack ack;
    if (!read_frames(socket_, std::move(first), 2, &f) || view(f[0]) != kinds::kAck ||
        !ack.ParseFromArray(f[1].data(), static_cast<int>(f[1].size()))) {
      ++malformed_;
      continue;
    }
    return ack;
  }
}

std::optional<cmd::Ack> CommandClient::request(const cmd::Command& c, const Options& options,
                                               const std::function<void(const cmd::Ack&)>& on_ack) {
  const std::string payload = c.SerializeAsString();
  // The next ack of this command before `deadline` (late acks of earlier
  // commands are skipped), reported to on_ack.
  auto next_ack = [&](double deadline) -> std::optional<cmd::Ack> {
    while (true) {
      const double left = deadline - monotonic_s();
      if (left <= 0)
        return std::nullopt;
      auto ack = receive(std::chrono::milliseconds(static_cast<long>(left * 1000.0) + 1));
      if (!ack)
        return std::nullopt;
      if (ack->command_id() != c.command_id())
        continue;
      if (on_ack)
        on_ack(*ack);
      return ack;
    }
  };
  std::optional<cmd::Ack> last;
  for (unsigned sends = 0; !last && sends <= options.retries; ++sends) {
    send_payload(payload);
    last = next_ack(monotonic_s() + options.ack_timeout_s);
  }
  while (last && !is_final(last->result())) {
    auto more = next_ack(monotonic_s() + options.done_timeout_s);
    if (!more)
      break;
    last = more;
  }
  return last;
}

}  // namespace triton::msg
