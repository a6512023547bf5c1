#include "triton/acoustic/auth.hpp"

#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <sys/stat.h>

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
    case VerifyResult::kMalformed:
      return "malformed";
    case VerifyResult::kForged:
      return "forged";
    case VerifyResult::kReplayed:
      return "replayed";
    case VerifyResult::kStale:
      return "stale";
  }
  return "?";
}

CommandVerifier::CommandVerifier(const config::AcousticAuthConfig& cfg, Bytes key,
                                 IssuerTable issuers)
    : max_age_s_(cfg.max_age_s()), mac_(key), issuers_(std::move(issuers)) {
  if (!(max_age_s_ > 0))
    throw std::invalid_argument("AcousticAuthConfig.max_age_s must be > 0, got " +
                                std::to_string(max_age_s_));
  if (key.size() < 16)
    throw std::invalid_argument("CommandVerifier: key must be >= 16 bytes, got " +
                                std::to_string(key.size()));
  if (issuers_.empty() || issuers_.size() > 16)
    throw std::invalid_argument("CommandVerifier: issuer table must hold 1..16 names, got " +
                                std::to_string(issuers_.size()));
}

CommandVerifier::CommandVerifier(const config::AcousticAuthConfig& cfg, Bytes key,
                                 IssuerTable issuers, std::uint32_t last_accepted_counter)
    : CommandVerifier(cfg, std::move(key), std::move(issuers)) {
  last_counter_ = last_accepted_counter;
  have_counter_ = true;
}

VerifyResult CommandVerifier::verify(const Bytes& frame, double now_s, cmd::Command* out) {
  cmd::Command c;
  std::uint32_t counter = 0;
  const CodecStatus st = decode_command(frame, issuers_, mac_, now_s, &c, &counter);
  if (st == CodecStatus::kBadTag) {
    ++counts_.forged;
    return VerifyResult::kForged;
  }
  if (st != CodecStatus::kOk) {
    ++counts_.malformed;
    return VerifyResult::kMalformed;
  }
  if (have_counter_ && counter <= last_counter_) {
    ++counts_.replayed;
    return VerifyResult::kReplayed;
  }
  if (std::abs(now_s - c.issued_s()) > max_age_s_) {
    ++counts_.stale;
    return VerifyResult::kStale;
  }
  last_counter_ = counter;
  have_counter_ = true;
  ++counts_.accepted;
  if (out)
    *out = std::move(c);
  return VerifyResult::kAccepted;
}

CommandSigner::CommandSigner(Bytes key, IssuerTable issuers, std::uint32_t first_counter)
    : mac_(key), issuers_(std::move(issuers)), next_(first_counter) {
  if (key.size() < 16)
    throw std::invalid_argument("CommandSigner: key must be >= 16 bytes, got " +
                                std::to_string(key.size()));
}

CodecStatus CommandSigner::sign(const cmd::Command& c, Bytes* out) {
  const CodecStatus st = encode_command(c, issuers_, next_, mac_, out);
  if (st == CodecStatus::kOk)
    ++next_;
  return st;
}

}  // namespace triton::acoustic
