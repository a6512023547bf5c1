#include "triton/gateway/usbl_pump.hpp"

namespace triton::gateway {

UsblLinePump::Output UsblLinePump::update(std::string_view bytes, double clock_s) {
  Output out;
  buffer_.append(bytes.data(), bytes.size());
  std::size_t start = 0, eol;
  while ((eol = buffer_.find('\n', start)) != std::string::npos) {
    const std::string line = buffer_.substr(start, eol - start);
    start = eol + 1;
    hw::UsblFix fix;
    const auto err = parser_.parse(line, &fix, clock_s);
    if (err != acoustic::UsblLineError::kNone) {
      const auto n = parser_.counts().rejected;
      if (n <= 3 || n % 100 == 0)
        out.log.push_back(std::string("USBL line rejected (") + acoustic::to_string(err) + "), " +
                          std::to_string(n) + " so far");
      continue;
    }
    out.fixes.push_back(std::move(fix));
  }
  buffer_.erase(0, start);
  if (buffer_.size() > kMaxLineBytes)
    buffer_.clear();
  return out;
}

}  // namespace triton::gateway
