#include "triton/acoustic/bits.hpp"

#include <cmath>

namespace triton::acoustic {

void BitWriter::write(std::uint64_t value, int bits) {
  // Whole chunks up to the next byte boundary at a time.
  while (bits > 0) {
    if (bits_ % 8 == 0)
      buf_.push_back(0);
    const int room = 8 - static_cast<int>(bits_ % 8);
    const int n = bits < room ? bits : room;
    const auto chunk = static_cast<unsigned>((value >> (bits - n)) & ((1u << n) - 1u));
    buf_.back() = static_cast<std::uint8_t>(buf_.back() | (chunk << (room - n)));
    bits_ += static_cast<std::size_t>(n);
    bits -= n;
  }
}

std::uint64_t BitReader::read(int bits) {
  if (!ok_ || bits < 0 || bits > 64 || pos_ + static_cast<std::size_t>(bits) > size_bits_) {
    ok_ = false;
    return 0;
  }
  std::uint64_t v = 0;
  while (bits > 0) {
    const int room = 8 - static_cast<int>(pos_ % 8);
    const int n = bits < room ? bits : room;
    const unsigned byte = data_[pos_ / 8];
    v = (v << n) | ((byte >> (room - n)) & ((1u << n) - 1u));
    pos_ += static_cast<std::size_t>(n);
    bits -= n;
  }
  return v;
}

double Field::max() const {
  return min + static_cast<double>((std::uint64_t{1} << bits) - 1) * resolution;
}

bool Field::quantise(double x, std::uint64_t* k) const {
  if (!std::isfinite(x))
    return false;
  const double kmax = static_cast<double>((std::uint64_t{1} << bits) - 1);
  double q = std::round((x - min) / resolution);
  if (q < 0 || q > kmax) {
    // Values within half a step of an end belong to it; beyond that the policy decides.
    if (policy == OutOfRange::kReject)
      return false;
    q = q < 0 ? 0 : kmax;
  }
  *k = static_cast<std::uint64_t>(q);
  return true;
}

std::uint64_t ModularTime::encode(double t_s) const {
  if (!std::isfinite(t_s))
    return 0;
  const double n = static_cast<double>(std::uint64_t{1} << bits);
  double q = std::fmod(std::round(t_s / resolution_s), n);
  if (q < 0)
    q += n;
  return static_cast<std::uint64_t>(q) & ((std::uint64_t{1} << bits) - 1);
}

double ModularTime::decode(std::uint64_t k, double reference_s) const {
  const double n = static_cast<double>(std::uint64_t{1} << bits);
  const double ref_k = std::isfinite(reference_s) ? reference_s / resolution_s : 0.0;
  const double wraps = std::round((ref_k - static_cast<double>(k)) / n);
  return (static_cast<double>(k) + wraps * n) * resolution_s;
}

double ModularTime::period_s() const {
  return static_cast<double>(std::uint64_t{1} << bits) * resolution_s;
}

}  // namespace triton::acoustic
