#pragma once
// SHA-256 (FIPS 180-4), streaming, to record which source file a city folder came from.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace tsrl {

class Sha256 {
 public:
  Sha256();
  void Update(const void* data, size_t size);
  void Update(std::string_view s) { Update(s.data(), s.size()); }
  // Lower-case hex digest. The object must not be updated afterwards.
  std::string HexDigest();

  // Whether the CPU's SHA instructions are used (where it has them); tests switch them off to
  // check the portable code too. Returns the previous setting.
  static bool SetAcceleratedForTesting(bool on);
  static bool Accelerated();

 private:
  void Blocks(const uint8_t* p, size_t blocks);
  void Block(const uint8_t* p);  // the portable code
  std::array<uint32_t, 8> h_;
  std::array<uint8_t, 64> buffer_{};
  size_t buffered_ = 0;
  uint64_t total_bytes_ = 0;
};

std::string Sha256Hex(std::string_view data);
// Hashes a whole file in chunks; throws UsageError naming it if it cannot be read.
std::string Sha256OfFile(const std::string& path);

}  // namespace tsrl
