#pragma once
// Hex encoding and SHA-256 (OpenSSL EVP, which uses the CPU's SHA extensions where present),
// for upload checksums, token hashes, request hashes and binary fields stored as text. Shared
// by the server and the CLI so both sides hash a file the same way.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace mocapnoise::api {

std::string HexEncode(std::string_view bytes);  // lower-case
std::string HexDecode(std::string_view hex);    // expects what HexEncode wrote
std::string Sha256Hex(std::string_view data);

// SHA-256 of a file's bytes; sets *size_bytes. Throws SpecError naming the path
// when the file cannot be read.
std::string FileSha256Hex(const std::string& path, uint64_t* size_bytes);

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

}  // namespace mocapnoise::api
