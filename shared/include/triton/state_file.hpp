// Small state files that must survive a crash or a power loss (replay counters, sequence
// numbers): written to PATH.tmp, flushed to the disk with fsync, renamed over PATH and the
// folder synced, so PATH holds either the old numbers or the new ones, whole. Read strictly: a
// file that is there but does not hold its numbers is an error, never a silent restart at 0.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace triton {

// The file's `count` unsigned integers (whitespace-separated). nullopt when the file does not
// exist; throws std::runtime_error naming the file and the problem when it exists but cannot be
// read or does not hold exactly `count` numbers.
std::optional<std::vector<std::uint64_t>> read_state_numbers(const std::string& path,
                                                             std::size_t count);

// Writes the numbers durably (creating the folder if needed). False, with *why set, when any
// step fails; PATH then still holds what it held.
bool write_state_numbers(const std::string& path, const std::vector<std::uint64_t>& numbers,
                         std::string* why = nullptr);

// Replaces PATH's content with `bytes` the same durable way (PATH.tmp, fsync, rename, folder
// fsync). False, with *why set, when a step fails; PATH then still holds what it held.
bool write_file_durably(const std::string& path, const std::string& bytes,
                        std::string* why = nullptr);

}  // namespace triton
