#include "triton/autonomy/input_buffer.hpp"

#include <stdexcept>

namespace triton::autonomy {

InputBuffer::InputBuffer(InputBufferConfig cfg) : cfg_(cfg) {
  if (cfg_.max_image_bytes == 0)
    throw std::invalid_argument("InputBufferConfig.max_image_bytes must be > 0");
  if (cfg_.max_samples == 0)
    throw std::invalid_argument("InputBufferConfig.max_samples must be > 0");
}

void InputBuffer::add(const hw::CameraImage& m) {
  const std::size_t bytes = m.data().size();
  if (bytes > cfg_.max_image_bytes) {
    ++dropped_images_;
    return;
  }
  while (image_bytes_ + bytes > cfg_.max_image_bytes && !in_.images.empty()) {
    image_bytes_ -= in_.images.front().data().size();
    in_.images.erase(in_.images.begin());
    ++dropped_images_;
  }
  in_.images.push_back(m);
  image_bytes_ += bytes;
}

Inputs InputBuffer::take() {
  Inputs out = std::move(in_);
  in_ = Inputs();
  image_bytes_ = 0;
  return out;
}

}  // namespace triton::autonomy
