#include "triton/acoustic/at_driver.hpp"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace triton::acoustic {
namespace {

// For "RECVIM,len,..." (data after the 9th comma) and "AT*SENDIM,len,..."
// (data after the 4th comma): the index where the data starts and its length,
// once the header is complete in `s`. nullopt if the line is not one of those
// or its header is not complete/valid yet.
std::optional<std::pair<std::size_t, std::size_t>> data_span(const std::string& s) {
  int commas = 0;
  if (s.rfind("RECVIM,", 0) == 0) {
    commas = 9;
  } else if (s.rfind("AT*SENDIM,", 0) == 0) {
    commas = 4;
  } else {
    return std::nullopt;
  }
  std::size_t pos = 0;
  std::size_t first = 0;
  for (int i = 0; i < commas; ++i) {
    pos = s.find(',', pos);
    if (pos == std::string::npos || pos > 128)
      return std::nullopt;
    if (i == 0)
      first = pos;
    ++pos;
  }
  const std::string len_text = s.substr(first + 1, s.find(',', first + 1) - first - 1);
  char* end = nullptr;
  const long len = std::strtol(len_text.c_str(), &end, 10);
  if (len_text.empty() || *end != '\0' || len < 0 || len > 64)
    return std::nullopt;
  return std::make_pair(pos, static_cast<std::size_t>(len));
}

}  // namespace

void AtFramer::feed(const char* data, std::size_t n) {
  buf_.append(data, n);
}

std::optional<std::string> AtFramer::next() {
  while (!buf_.empty()) {
    // A data-carrying line: its terminator is after exactly `len` data bytes.
    std::size_t end = std::string::npos;
    auto header_end = buf_.find("\r\n");
    if (auto span = data_span(buf_)) {
      const std::size_t term = span->first + span->second;
      if (buf_.size() < term + 2)
        return std::nullopt;  // wait for the rest of the data
      if (buf_.compare(term, 2, "\r\n") == 0) {
        end = term;
      } else {
        end = header_end;  // length lies: fall back to the first terminator
      }
    } else {
      end = header_end;
    }
    if (end == std::string::npos) {
      if (buf_.size() > kMaxLine) {
        buf_.clear();
        ++dropped_;
      }
      return std::nullopt;
    }
    std::string line = buf_.substr(0, end);
    buf_.erase(0, end + 2);
    if (line.empty())
      continue;
    if (line.size() > kMaxLine) {
      ++dropped_;
      continue;
    }
    return line;
  }
  return std::nullopt;
}

ModemDriver::ModemDriver(std::uint32_t peer_address, Options options)
    : peer_(peer_address), opt_(options), backoff_s_(options.refused_backoff_s) {
  auto positive = [](double v, const char* name) {
    if (!(v > 0))
      throw std::invalid_argument(std::string("ModemDriver: ") + name + " must be > 0, got " +
                                  std::to_string(v));
  };
  positive(opt_.answer_timeout_s, "answer_timeout_s");
  positive(opt_.refused_backoff_s, "refused_backoff_s");
  if (!(opt_.refused_backoff_max_s >= opt_.refused_backoff_s))
    throw std::invalid_argument("ModemDriver: refused_backoff_max_s " +
                                std::to_string(opt_.refused_backoff_max_s) +
                                " is below refused_backoff_s");
}

bool ModemDriver::busy(double now_s) {
  if (outstanding_ && now_s - sent_s_ > opt_.answer_timeout_s) {
    outstanding_ = false;  // a hung modem: the link's own retries take over
    ++counts_.timed_out;
  }
  return outstanding_ || (refused_ && now_s < retry_at_s_);
}

std::string ModemDriver::send(const Bytes& payload, bool ack, double now_s) {
  if (busy(now_s) || payload.empty() || payload.size() > 64)
    return {};
  outstanding_ = true;
  sent_s_ = now_s;
  want_ack_ = ack;
  last_payload_ = payload;
  ++counts_.sent;
  return format_sendim({peer_, ack, payload}) + "\r\n";
}

void ModemDriver::reset() {
  outstanding_ = false;
}

std::optional<Bytes> ModemDriver::take_refused() {
  auto r = std::move(refused_);
  refused_.reset();
  return r;
}

std::vector<ModemDriver::Event> ModemDriver::feed(const char* data, std::size_t n) {
  framer_.feed(data, n);
  std::vector<Event> out;
  while (auto line = framer_.next()) {
    Event e;
    e.line = *line;
    if (auto r = parse_recvim(*line)) {
      e.kind = Event::Kind::kReceived;
      e.peer = r->src;
      e.payload = std::move(r->data);
      ++counts_.received;
    } else if (auto d = parse_deliveredim(*line)) {
      e.kind = Event::Kind::kDelivered;
      e.peer = *d;
      outstanding_ = false;
      backoff_s_ = opt_.refused_backoff_s;
      ++counts_.delivered;
    } else if (auto f = parse_failedim(*line)) {
      e.kind = Event::Kind::kFailed;
      e.peer = *f;
      outstanding_ = false;
      backoff_s_ = opt_.refused_backoff_s;
      ++counts_.failed;
    } else if (*line == "OK") {
      if (!want_ack_) {
        outstanding_ = false;  // without ack the modem is done once it took the message
        backoff_s_ = opt_.refused_backoff_s;
      }
      continue;
    } else if (line->rfind("ERROR", 0) == 0 || line->rfind("BUSY", 0) == 0) {
      e.kind = Event::Kind::kRefused;
      e.peer = peer_;
      if (outstanding_) {
        refused_ = last_payload_;
        // Not at once: a busy modem answers a resend at once with ERROR again.
        retry_at_s_ = sent_s_ + backoff_s_;
        backoff_s_ = std::min(2 * backoff_s_, opt_.refused_backoff_max_s);
      }
      outstanding_ = false;
      ++counts_.refused;
    } else {
      ++counts_.malformed;
      continue;
    }
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace triton::acoustic
