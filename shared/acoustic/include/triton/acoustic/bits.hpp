// Bit packing for the acoustic link: MSB-first writer/reader and bounded fixed-point fields.
// No I/O, no allocation beyond the output buffer. A reader never reads past its end: it
// reports failure instead.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace triton::acoustic {

using Bytes = std::vector<std::uint8_t>;

// Appends fields MSB-first; the last byte is zero-padded.
class BitWriter {
 public:
  // Writes the low `bits` (0..64) bits of `value`.
  void write(std::uint64_t value, int bits);
  std::size_t bit_count() const { return bits_; }
  const Bytes& bytes() const { return buf_; }

 private:
  Bytes buf_;
  std::size_t bits_ = 0;
};

// Reads fields MSB-first from a buffer it does not own. After a read past the end, ok() is
// false and every further read returns 0.
class BitReader {
 public:
  BitReader(const std::uint8_t* data, std::size_t size) : data_(data), size_bits_(size * 8) {}
  explicit BitReader(const Bytes& b) : BitReader(b.data(), b.size()) {}
  std::uint64_t read(int bits);
  bool ok() const { return ok_; }
  std::size_t bits_left() const { return ok_ ? size_bits_ - pos_ : 0; }

 private:
  const std::uint8_t* data_;
  std::size_t size_bits_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

// What a field does with a value outside its range.
enum class OutOfRange { kSaturate, kReject };

// A bounded fixed-point field: value = min + k * resolution, k in [0, 2^bits - 1].
struct Field {
  double min;
  double resolution;
  int bits;
  OutOfRange policy;
  double max() const;
  // Quantises `x` into k. Returns false (k untouched) for NaN, or out of range with kReject.
  bool quantise(double x, std::uint64_t* k) const;
  double value(std::uint64_t k) const { return min + static_cast<double>(k) * resolution; }
};

// A time on a modular fixed-point counter (period resolution * 2^bits), unwrapped at decode
// to the value closest to a reference time (the receiver's clock).
struct ModularTime {
  double resolution_s;
  int bits;
  std::uint64_t encode(double t_s) const;
  double decode(std::uint64_t k, double reference_s) const;
  double period_s() const;
};

}  // namespace triton::acoustic
