#include "triton/acoustic/auth.hpp"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace triton::acoustic {

Bytes hmac_sha256(const Bytes& key, const std::uint8_t* data, std::size_t size) {
  Bytes out(32);
  unsigned int len = 0;
  HMAC(EVP_sha256(), key.data(), static_cast<int>(key.size()), data, size, out.data(), &len);
  out.resize(len);
  return out;
}

struct HmacSha256::State {
  EVP_MD* md = nullptr;
  EVP_MD_CTX* inner = nullptr;  // SHA-256 state after absorbing key ^ ipad
  EVP_MD_CTX* outer = nullptr;  // SHA-256 state after absorbing key ^ opad
  EVP_MD_CTX* work = nullptr;
};

HmacSha256::HmacSha256(const Bytes& key) : s_(new State) {
  constexpr std::size_t kBlock = 64;
  s_->md = EVP_MD_fetch(nullptr, "SHA256", nullptr);
  s_->inner = EVP_MD_CTX_new();
  s_->outer = EVP_MD_CTX_new();
  s_->work = EVP_MD_CTX_new();
  if (!s_->md || !s_->inner || !s_->outer || !s_->work) {
    EVP_MD_CTX_free(s_->work);
    EVP_MD_CTX_free(s_->outer);
    EVP_MD_CTX_free(s_->inner);
    EVP_MD_free(s_->md);
    delete s_;
    throw std::runtime_error("HmacSha256: OpenSSL SHA256 unavailable");
  }
  Bytes k = key;
  if (k.size() > kBlock) {
    k.assign(32, 0);
    unsigned int len = 0;
    EVP_Digest(key.data(), key.size(), k.data(), &len, s_->md, nullptr);
  }
  k.resize(kBlock, 0);
  Bytes ipad(kBlock), opad(kBlock);
  for (std::size_t i = 0; i < kBlock; ++i) {
    ipad[i] = static_cast<std::uint8_t>(k[i] ^ 0x36);
    opad[i] = static_cast<std::uint8_t>(k[i] ^ 0x5c);
  }
  EVP_DigestInit_ex(s_->inner, s_->md, nullptr);
  EVP_DigestUpdate(s_->inner, ipad.data(), kBlock);
  EVP_DigestInit_ex(s_->outer, s_->md, nullptr);
  EVP_DigestUpdate(s_->outer, opad.data(), kBlock);
}

HmacSha256::~HmacSha256() {
  EVP_MD_CTX_free(s_->work);
  EVP_MD_CTX_free(s_->outer);
  EVP_MD_CTX_free(s_->inner);
  EVP_MD_free(s_->md);
  delete s_;
}

Bytes HmacSha256::mac(const std::uint8_t* data, std::size_t size) const {
  Bytes inner_hash(32);
  Bytes out(32);
  unsigned int len = 0;
  EVP_MD_CTX_copy_ex(s_->work, s_->inner);
  EVP_DigestUpdate(s_->work, data, size);
  EVP_DigestFinal_ex(s_->work, inner_hash.data(), &len);
  EVP_MD_CTX_copy_ex(s_->work, s_->outer);
  EVP_DigestUpdate(s_->work, inner_hash.data(), inner_hash.size());
  EVP_DigestFinal_ex(s_->work, out.data(), &len);
  return out;
}

Bytes load_key_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw std::runtime_error("acoustic key file '" + path + "': cannot be read");
  if (!S_ISREG(st.st_mode))
    throw std::runtime_error("acoustic key file '" + path + "': not a regular file");
  const unsigned mode = static_cast<unsigned>(st.st_mode) & 07777u;
  if ((mode & 077u) != 0) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "%04o", mode);
    throw std::runtime_error("acoustic key file '" + path + "' has mode " + buf +
                             ": it must be readable by its owner only (chmod 600)");
  }
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error("acoustic key file '" + path + "': cannot be opened");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string hex;
  for (char ch : ss.str()) {
    if (std::isspace(static_cast<unsigned char>(ch)))
      continue;
    if (!std::isxdigit(static_cast<unsigned char>(ch)))
      throw std::runtime_error("acoustic key file '" + path + "': not hex digits");
    hex.push_back(ch);
  }
  if (hex.size() % 2 != 0 || hex.size() < 32)
    throw std::runtime_error("acoustic key file '" + path +
                             "': need an even number of hex digits, at least 32 (16 bytes)");
  Bytes key;
  for (std::size_t i = 0; i < hex.size(); i += 2)
    key.push_back(static_cast<std::uint8_t>(std::stoi(hex.substr(i, 2), nullptr, 16)));
  return key;
}

const char* to_string(VerifyResult r) {
  switch (r) {
    case VerifyResult::kAccepted:
      return "accepted";
    case VerifyResult::kRepeat:
      return "repeat";
    case VerifyResult::kMalformed:
      return "malformed";
    case VerifyResult::kForeignSource:
      return "foreign source";
    case VerifyResult::kForged:
      return "forged";
    case VerifyResult::kReplayed:
      return "replayed";
    case VerifyResult::kStale:
      return "stale";
  }
  return "?";
}

std::string describe(const VerifierCounts& c) {
  std::string s = std::to_string(c.accepted) + " accepted";
  if (c.repeats > 0)
    s += " (and " + std::to_string(c.repeats) + " modem repeats)";
  const std::pair<std::uint64_t, const char*> refused[] = {{c.malformed, "malformed"},
                                                           {c.foreign, "from a foreign address"},
                                                           {c.forged, "forged"},
                                                           {c.replayed, "replayed"},
                                                           {c.stale, "stale"}};
  const char* sep = "; refused: ";
  for (const auto& [n, what] : refused) {
    if (n == 0)
      continue;
    s += sep + std::to_string(n) + " " + what;
    sep = ", ";
  }
  return s;
}

std::uint64_t counter_of_wall(double wall_s) {
  if (!(wall_s > 0))
    return 0;
  const double ms = std::floor(wall_s * 1000.0);
  return ms >= static_cast<double>(kCounterMax) ? kCounterMax : static_cast<std::uint64_t>(ms);
}

double wall_of_counter(std::uint64_t counter) {
  return static_cast<double>(counter) / 1000.0;
}

namespace {

std::uint8_t address_byte(std::uint32_t a, const char* what) {
  if (a > 254)
    throw std::invalid_argument(std::string(what) + " modem address must be 0..254, got " +
                                std::to_string(a));
  return static_cast<std::uint8_t>(a);
}

void check_key(const Bytes& key, const char* who) {
  if (key.size() < 16)
    throw std::invalid_argument(std::string(who) + ": key must be >= 16 bytes, got " +
                                std::to_string(key.size()));
}

// The tag's input: source and destination addresses, then body || counter.
Bytes tag_of(const HmacSha256& mac, std::uint8_t source, std::uint8_t destination,
             const std::uint8_t* signed_bytes, std::size_t n) {
  Bytes in;
  in.reserve(n + 2);
  in.push_back(source);
  in.push_back(destination);
  in.insert(in.end(), signed_bytes, signed_bytes + n);
  Bytes t = mac.mac(in.data(), in.size());
  t.resize(kTagBytes);
  return t;
}

}  // namespace

FrameSealer::FrameSealer(const Bytes& key, std::uint32_t source, std::uint32_t destination,
                         std::uint64_t reserved, double reserve_s)
    : mac_((check_key(key, "FrameSealer"), key)),
      source_(address_byte(source, "FrameSealer: source")),
      destination_(address_byte(destination, "FrameSealer: destination")),
      reserve_ms_(0),
      reserved_(std::min(reserved, kCounterMax)),
      last_(reserved_ > 0 ? reserved_ - 1 : 0) {
  if (!(reserve_s >= 1 && reserve_s <= 3600))
    throw std::invalid_argument("FrameSealer: reserve_s must be in [1, 3600] s, got " +
                                std::to_string(reserve_s));
  reserve_ms_ = static_cast<std::uint64_t>(reserve_s * 1000.0);
}

std::optional<Bytes> FrameSealer::seal(const Bytes& body, double wall_s,
                                       std::optional<std::uint64_t>* persist) {
  if (last_ >= kCounterMax)
    return std::nullopt;
  const std::uint64_t c = std::max(last_ + 1, counter_of_wall(wall_s));
  if (c >= reserved_) {
    reserved_ = std::min(kCounterMax, c + reserve_ms_);
    if (persist)
      *persist = reserved_;
  }
  last_ = c;
  Bytes frame = body;
  for (int i = static_cast<int>(kCounterBytes) - 1; i >= 0; --i)
    frame.push_back(static_cast<std::uint8_t>(c >> (8 * i)));
  const Bytes t = tag_of(mac_, source_, destination_, frame.data(), frame.size());
  frame.insert(frame.end(), t.begin(), t.end());
  return frame;
}

FrameOpener::FrameOpener(const config::AcousticAuthConfig& cfg, const Bytes& peer_key,
                         std::uint32_t peer, std::uint32_t own, std::uint64_t last_accepted)
    : max_age_s_(cfg.max_age_s()),
      mac_((check_key(peer_key, "FrameOpener"), peer_key)),
      peer_(address_byte(peer, "FrameOpener: peer")),
      own_(address_byte(own, "FrameOpener: own")),
      last_(last_accepted) {
  if (!(max_age_s_ > 0))
    throw std::invalid_argument("AcousticAuthConfig.max_age_s must be > 0, got " +
                                std::to_string(max_age_s_));
  // A node restarted from its state seals up to counter_reserve_s ahead of its clock.
  if (!(cfg.counter_reserve_s() < max_age_s_))
    throw std::invalid_argument("AcousticAuthConfig.counter_reserve_s (" +
                                std::to_string(cfg.counter_reserve_s()) +
                                " s) must be below max_age_s (" + std::to_string(max_age_s_) +
                                " s): a node restarted from its state would send stale frames");
}

VerifyResult FrameOpener::open(const Bytes& frame, std::uint32_t source, double wall_s,
                               Bytes* body) {
  if (source != peer_) {
    ++counts_.foreign;
    return VerifyResult::kForeignSource;
  }
  if (frame.size() <= kSealBytes) {
    ++counts_.malformed;
    return VerifyResult::kMalformed;
  }
  const std::size_t signed_n = frame.size() - kTagBytes;
  const Bytes t = tag_of(mac_, peer_, own_, frame.data(), signed_n);
  if (CRYPTO_memcmp(t.data(), frame.data() + signed_n, kTagBytes) != 0) {
    ++counts_.forged;
    return VerifyResult::kForged;
  }
  std::uint64_t c = 0;
  for (std::size_t i = signed_n - kCounterBytes; i < signed_n; ++i)
    c = (c << 8) | frame[i];
  if (c == last_ && last_ != 0) {
    ++counts_.repeats;
    return VerifyResult::kRepeat;
  }
  if (c <= last_) {
    ++counts_.replayed;
    return VerifyResult::kReplayed;
  }
  if (std::abs(wall_of_counter(c) - wall_s) > max_age_s_) {
    ++counts_.stale;
    return VerifyResult::kStale;
  }
  last_ = c;
  ++counts_.accepted;
  if (body)
    body->assign(frame.begin(),
                 frame.begin() + static_cast<std::ptrdiff_t>(signed_n - kCounterBytes));
  return VerifyResult::kAccepted;
}

}  // namespace triton::acoustic
