#pragma once
// SHA-256 (FIPS 180-4), streaming, to record which source file a city folder came from and to
// check weight files. OpenSSL's EVP digest does the work (with the CPU's SHA instructions where
// it has them).

#include <memory>
#include <string>
#include <string_view>

struct evp_md_ctx_st;

namespace tsrl {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256& other);
  Sha256& operator=(const Sha256& other);
  Sha256(Sha256&&) noexcept;
  Sha256& operator=(Sha256&&) noexcept;

  void Update(const void* data, size_t size);
  void Update(std::string_view s) { Update(s.data(), s.size()); }
  // Lower-case hex digest. The object must not be updated afterwards.
  std::string HexDigest();

 private:
  struct ContextDeleter {
    void operator()(evp_md_ctx_st* ctx) const;
  };
  std::unique_ptr<evp_md_ctx_st, ContextDeleter> ctx_;
};

std::string Sha256Hex(std::string_view data);
// Hashes a whole file in chunks; throws UsageError naming it if it cannot be read.
std::string Sha256OfFile(const std::string& path);

}  // namespace tsrl
