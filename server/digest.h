#pragma once
// Hex encoding and SHA-256 (OpenSSL), for upload checksums, token hashes, request hashes and
// binary fields stored as text.

#include <memory>
#include <string>
#include <string_view>

namespace mocapnoise::server {

std::string HexEncode(std::string_view bytes);  // lower-case
std::string HexDecode(std::string_view hex);    // expects what HexEncode wrote
std::string Sha256Hex(std::string_view data);

// Incremental SHA-256.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  void Update(const void* data, size_t n);
  std::string HexDigest();  // ends the digest

 private:
  struct Ctx;
  std::unique_ptr<Ctx> ctx_;
};

}  // namespace mocapnoise::server
