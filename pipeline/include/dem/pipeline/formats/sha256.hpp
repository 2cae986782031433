#pragma once
// SHA-256 through OpenSSL's EVP interface: the digest behind state hashes.
#include <cstddef>
#include <memory>
#include <string>
#include <string_view>

struct evp_md_ctx_st;  // OpenSSL's EVP_MD_CTX, kept out of this header

namespace dem::pipeline {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(Sha256&&) noexcept;
  Sha256& operator=(Sha256&&) noexcept;
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void update(const void* data, size_t size);
  void update(std::string_view text) { update(text.data(), text.size()); }
  // Lower-case hex of the digest of everything fed so far. Does not end the stream: more
  // update() calls may follow, and a later hex_digest() covers them too.
  std::string hex_digest() const;

 private:
  struct ContextDeleter {
    void operator()(evp_md_ctx_st* context) const;
  };
  std::unique_ptr<evp_md_ctx_st, ContextDeleter> context_;
};

// One-shot digest of a byte string, as lower-case hex.
std::string sha256_hex(std::string_view bytes);

}  // namespace dem::pipeline
