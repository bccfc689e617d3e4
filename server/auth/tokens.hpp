#pragma once
// Bearer-token authentication: a tokens file maps tokens to principals, one
// "TOKEN PRINCIPAL" pair per line ('#' starts a comment). Without a file every
// caller is the principal "local" (and the server listens on loopback only).
// The server re-reads the file on SIGHUP (`replaceWith`, safe while calls
// are being authenticated); a file that does not load leaves the tokens as
// they were.
#include <cstddef>
#include <map>
#include <mutex>
#include <optional>
#include <string>

namespace slidewave::server {

class Tokens {
 public:
  Tokens() = default;
  Tokens(Tokens&& other) noexcept : map_(std::move(other.map_)) {}
  Tokens& operator=(Tokens&& other) noexcept;
  // Throws std::runtime_error naming the file and line on a malformed file.
  static Tokens load(const std::string& path);
  bool enabled() const;
  std::size_t size() const;
  // The principal of an "authorization" header value, if any.
  std::optional<std::string> principal(const std::string& authorization) const;
  // Takes the tokens of `fresh` (loaded from the file again) in place of these.
  void replaceWith(Tokens&& fresh);

 private:
  mutable std::mutex mu_;
  std::map<std::string, std::string> map_;
};

}  // namespace slidewave::server
