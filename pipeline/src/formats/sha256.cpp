#include "dem/pipeline/formats/sha256.hpp"

#include <openssl/err.h>
#include <openssl/evp.h>

#include <stdexcept>

namespace dem::pipeline {

namespace {

[[noreturn]] void fail(const char* what) {
  char reason[256] = "no OpenSSL reason given";
  if (const unsigned long code = ERR_get_error(); code != 0)
    ERR_error_string_n(code, reason, sizeof reason);
  throw std::runtime_error(std::string("SHA-256: ") + what + ": " + reason);
}

}  // namespace

void Sha256::ContextDeleter::operator()(evp_md_ctx_st* context) const {
  EVP_MD_CTX_free(context);
}

Sha256::Sha256() : context_(EVP_MD_CTX_new()) {
  if (!context_) fail("cannot allocate a digest context");
  if (EVP_DigestInit_ex(context_.get(), EVP_sha256(), nullptr) != 1) fail("cannot initialise");
}

Sha256::~Sha256() = default;
Sha256::Sha256(Sha256&&) noexcept = default;
Sha256& Sha256::operator=(Sha256&&) noexcept = default;

void Sha256::update(const void* data, size_t size) {
  if (!context_) throw std::logic_error("SHA-256: update on a moved-from object");
  if (size == 0) return;
  if (EVP_DigestUpdate(context_.get(), data, size) != 1) fail("cannot update the digest");
}

std::string Sha256::hex_digest() const {
  if (!context_) throw std::logic_error("SHA-256: hex_digest on a moved-from object");
  // Finalise a copy, so that the running stream stays open for more data.
  std::unique_ptr<evp_md_ctx_st, ContextDeleter> copy(EVP_MD_CTX_new());
  if (!copy || EVP_MD_CTX_copy_ex(copy.get(), context_.get()) != 1)
    fail("cannot copy the digest context");
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_DigestFinal_ex(copy.get(), digest, &length) != 1) fail("cannot finalise the digest");
  static constexpr char hex[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * length);
  for (unsigned int b = 0; b < length; ++b) {
    out.push_back(hex[digest[b] >> 4]);
    out.push_back(hex[digest[b] & 0x0f]);
  }
  return out;
}

std::string sha256_hex(std::string_view bytes) {
  Sha256 hash;
  hash.update(bytes);
  return hash.hex_digest();
}

}  // namespace dem::pipeline
