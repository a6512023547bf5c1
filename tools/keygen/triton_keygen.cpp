// triton-keygen: a ZeroMQ CURVE key pair for a gateway or a console.
//   triton-keygen [--name NAME] BASE
// writes BASE.key (public + secret, mode 0600) and BASE.pub (public, 0644), and
// prints the allowed-keys line "<public key> NAME" for the gateway's
// curve_allowed_keys_file.
//   triton-keygen --acoustic PATH
// writes a fresh 32-byte acoustic HMAC key as hex (mode 0600): one per node, for
// AcousticAuthConfig.surface_key_file or vehicle_key_file (each file on both the gateway
// and the vehicle: its node seals with it, the other end opens with it).
#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include "triton/msg/curve.hpp"

namespace {

int acoustic_key(const std::string& path) {
  std::ifstream rnd("/dev/urandom", std::ios::binary);
  unsigned char key[32];
  if (!rnd.read(reinterpret_cast<char*>(key), sizeof key)) {
    std::cerr << "triton-keygen: cannot read /dev/urandom\n";
    return 1;
  }
  std::remove(path.c_str());
  std::ofstream out(path);
  if (!out || ::chmod(path.c_str(), 0600) != 0) {
    std::cerr << "triton-keygen: cannot write '" << path << "'\n";
    return 1;
  }
  static const char* hex = "0123456789abcdef";
  for (unsigned char b : key)
    out << hex[b >> 4] << hex[b & 15];
  out << "\n";
  if (!out.flush()) {
    std::cerr << "triton-keygen: cannot write '" << path << "'\n";
    return 1;
  }
  std::cout << path << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string name;
  std::string base;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << "usage: triton-keygen [--name NAME] BASE\n"
                   "       triton-keygen --acoustic PATH\n"
                   "Writes BASE.key (mode 0600) and BASE.pub; prints the allowed-keys line.\n"
                   "--acoustic: a 32-byte HMAC key (hex, mode 0600) for the acoustic link.\n";
      return 0;
    }
    if (a == "--acoustic" && i + 1 < argc && argc == 3)
      return acoustic_key(argv[i + 1]);
    if (a == "--name" && i + 1 < argc) {
      name = argv[++i];
    } else if (base.empty() && !a.empty() && a[0] != '-') {
      base = a;
    } else {
      std::cerr << "triton-keygen: unexpected argument '" << a << "' (see --help)\n";
      return 2;
    }
  }
  if (base.empty()) {
    std::cerr << "triton-keygen: missing BASE (see --help)\n";
    return 2;
  }
  try {
    const auto pair = triton::msg::curve::generate();
    triton::msg::curve::write_key_files(base, pair);
    std::cout << pair.public_z85 << (name.empty() ? "" : " " + name) << "\n";
  } catch (const std::exception& e) {
    std::cerr << "triton-keygen: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
