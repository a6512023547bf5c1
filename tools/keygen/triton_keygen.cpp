// triton-keygen: a ZeroMQ CURVE key pair for a gateway or a console.
//   triton-keygen [--name NAME] BASE
// writes BASE.key (public + secret, mode 0600) and BASE.pub (public, 0644), and
// prints the allowed-keys line "<public key> NAME" for the gateway's
// curve_allowed_keys_file.
#include <iostream>
#include <string>

#include "triton/msg/curve.hpp"

int main(int argc, char** argv) {
  std::string name;
  std::string base;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << "usage: triton-keygen [--name NAME] BASE\n"
                   "Writes BASE.key (mode 0600) and BASE.pub; prints the allowed-keys line.\n";
      return 0;
    }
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
