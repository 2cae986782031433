#include "dem/pipeline/formats/sha256.hpp"

#include <gtest/gtest.h>

#include <string>

namespace dem::pipeline {
namespace {

// Expected digests: the examples of FIPS 180-2, appendix B.
TEST(Sha256, DigestOfAbcIsTheFipsExample) {
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Sha256, DigestOfTheTwoBlockFipsExample) {
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Sha256, DigestOfAMillionAs) {
  Sha256 hash;
  const std::string thousand(1000, 'a');
  for (int block = 0; block < 1000; ++block) hash.update(thousand);
  EXPECT_EQ(hash.hex_digest(), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, DigestOfNothing) {
  EXPECT_EQ(Sha256().hex_digest(),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(Sha256, PiecewiseUpdatesEqualOneShot) {
  Sha256 hash;
  hash.update("a", 1);
  hash.update("", 0);
  hash.update(std::string("bc"));
  EXPECT_EQ(hash.hex_digest(), sha256_hex("abc"));
}

TEST(Sha256, DigestDoesNotEndTheStream) {
  Sha256 hash;
  hash.update("ab");
  EXPECT_EQ(hash.hex_digest(), sha256_hex("ab"));
  hash.update("c");
  EXPECT_EQ(hash.hex_digest(), sha256_hex("abc"));
  EXPECT_EQ(hash.hex_digest(), sha256_hex("abc"));
}

}  // namespace
}  // namespace dem::pipeline
