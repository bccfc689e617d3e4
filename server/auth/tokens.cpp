#include "auth/tokens.hpp"

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace slidewave::server {

Tokens Tokens::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read tokens file " + path);
  Tokens t;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ss(line);
    std::string token, principal, extra;
    if (!(ss >> token)) continue;
    if (!(ss >> principal) || (ss >> extra))
      throw std::runtime_error(path + ":" + std::to_string(n) + ": expected 'TOKEN PRINCIPAL'");
    t.map_[token] = principal;
  }
  if (t.map_.empty()) throw std::runtime_error(path + ": no tokens");
  return t;
}

Tokens& Tokens::operator=(Tokens&& other) noexcept {
  replaceWith(std::move(other));
  return *this;
}

bool Tokens::enabled() const {
  std::lock_guard<std::mutex> lock(mu_);
  return !map_.empty();
}

std::size_t Tokens::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return map_.size();
}

void Tokens::replaceWith(Tokens&& fresh) {
  std::map<std::string, std::string> m;
  {
    std::lock_guard<std::mutex> lock(fresh.mu_);
    m.swap(fresh.map_);
  }
  std::lock_guard<std::mutex> lock(mu_);
  map_.swap(m);
}

std::optional<std::string> Tokens::principal(const std::string& authorization) const {
  std::lock_guard<std::mutex> lock(mu_);
  if (map_.empty()) return std::string("local");
  const std::string prefix = "Bearer ";
  if (authorization.compare(0, prefix.size(), prefix) != 0) return std::nullopt;
  const auto it = map_.find(authorization.substr(prefix.size()));
  if (it == map_.end()) return std::nullopt;
  return it->second;
}

}  // namespace slidewave::server
