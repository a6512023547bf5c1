#include "mutator.hpp"

#include <algorithm>
#include <array>

namespace triton::fuzz {

std::string Mutator::mutate(const std::string& in, const std::vector<std::string>& corpus,
                            std::size_t max_size) {
  static constexpr std::array<std::uint8_t, 10> kInteresting{0x00, 0x01, 0x7f, 0x80, 0xff,
                                                             0x0a, 0x22, 0x2c, 0x3a, 0x30};
  std::string m = in;
  const std::size_t edits = 1 + below(4);
  for (std::size_t e = 0; e < edits; ++e) {
    switch (below(9)) {
      case 0:  // flip a bit
        if (!m.empty())
          m[below(m.size())] ^= static_cast<char>(1u << below(8));
        break;
      case 1:  // set a byte
        if (!m.empty())
          m[below(m.size())] = static_cast<char>(rng_());
        break;
      case 2:  // an interesting value
        if (!m.empty())
          m[below(m.size())] = static_cast<char>(kInteresting[below(kInteresting.size())]);
        break;
      case 3:  // insert bytes
        m.insert(below(m.size() + 1), 1 + below(8), static_cast<char>(rng_()));
        break;
      case 4: {  // erase a range
        if (m.empty())
          break;
        const std::size_t at = below(m.size());
        m.erase(at, 1 + below(std::min<std::size_t>(m.size() - at, 16)));
        break;
      }
      case 5: {  // duplicate a range somewhere else
        if (m.empty())
          break;
        const std::size_t at = below(m.size());
        const std::string piece = m.substr(at, 1 + below(std::min<std::size_t>(m.size() - at, 32)));
        m.insert(below(m.size() + 1), piece);
        break;
      }
      case 6:  // truncate
        m.resize(below(m.size() + 1));
        break;
      case 7: {  // splice: our head, another entry's tail
        if (corpus.empty())
          break;
        const std::string& other = corpus[below(corpus.size())];
        const std::size_t cut = below(m.size() + 1);
        const std::size_t from = below(other.size() + 1);
        m = m.substr(0, cut) + other.substr(from);
        break;
      }
      default: {  // overwrite a little-endian integer with an edge value
        if (m.size() < 4)
          break;
        const std::size_t at = below(m.size() - 3);
        const std::array<std::uint32_t, 5> edge{0, 1, 0x7fffffffU, 0x80000000U, 0xffffffffU};
        const std::uint32_t v = edge[below(edge.size())];
        for (int i = 0; i < 4; ++i)
          m[at + static_cast<std::size_t>(i)] = static_cast<char>((v >> (8 * i)) & 0xffU);
      }
    }
  }
  if (m.size() > max_size)
    m.resize(max_size);
  return m;
}

}  // namespace triton::fuzz
