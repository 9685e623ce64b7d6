#include "static_files.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

namespace drape::net {
namespace fs = std::filesystem;
namespace {

constexpr std::uintmax_t kMaxFileBytes = 64u << 20;

HttpResponse refuse(int status, std::string why) {
  HttpResponse r;
  r.status = status;
  r.body = std::move(why) + "\n";
  return r;
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

std::optional<std::string> percent_decode(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (s[k] != '%') {
      out += s[k];
      continue;
    }
    if (k + 2 >= s.size()) return std::nullopt;
    const int hi = hex_value(s[k + 1]);
    const int lo = hex_value(s[k + 2]);
    if (hi < 0 || lo < 0) return std::nullopt;
    out += static_cast<char>(hi * 16 + lo);
    k += 2;
  }
  return out;
}

std::optional<std::string> content_type_for(const std::string& file_name) {
  static const std::map<std::string, std::string> types{{".html", "text/html; charset=utf-8"},
                                                        {".js", "text/javascript; charset=utf-8"},
                                                        {".mjs", "text/javascript; charset=utf-8"},
                                                        {".css", "text/css; charset=utf-8"},
                                                        {".json", "application/json"},
                                                        {".map", "application/json"},
                                                        {".png", "image/png"},
                                                        {".jpg", "image/jpeg"},
                                                        {".svg", "image/svg+xml"},
                                                        {".ico", "image/x-icon"},
                                                        {".txt", "text/plain; charset=utf-8"},
                                                        {".wasm", "application/wasm"}};
  const auto it = types.find(fs::path(file_name).extension().string());
  if (it == types.end()) return std::nullopt;
  return it->second;
}

HttpResponse serve_static(const std::string& root, const std::string& target) {
  std::string path = target.substr(0, target.find_first_of("?#"));
  if (path.empty() || path[0] != '/') return refuse(400, "bad request: the path must start with /");
  const std::optional<std::string> decoded = percent_decode(path);
  if (!decoded) return refuse(400, "bad request: malformed percent-encoding");
  std::string relative = decoded->substr(1);
  if (relative.empty() || relative.back() == '/') relative += "index.html";

  // Split and refuse every segment that could step outside the root.
  std::vector<std::string> segments;
  std::istringstream parts(relative);
  for (std::string segment; std::getline(parts, segment, '/');) {
    if (segment.empty() || segment == "." || segment == ".." || segment.find('\0') != std::string::npos ||
        segment.find('\\') != std::string::npos)
      return refuse(400, "bad request: the path may not contain empty, '.' or '..' segments");
    segments.push_back(segment);
  }
  const std::optional<std::string> type = content_type_for(segments.back());
  if (!type) return refuse(403, "forbidden: this file type is not served");

  std::error_code ec;
  const fs::path base = fs::canonical(root, ec);
  if (ec) return refuse(404, "not found: the server has no web directory");
  fs::path file = base;
  for (const std::string& s : segments) file /= s;
  const fs::path real = fs::canonical(file, ec);
  if (ec || !fs::is_regular_file(real, ec)) return refuse(404, "not found");
  // A symbolic link inside the root may point out of it.
  const auto mismatch = std::mismatch(base.begin(), base.end(), real.begin(), real.end());
  if (mismatch.first != base.end()) return refuse(403, "forbidden: outside the web directory");
  if (fs::file_size(real, ec) > kMaxFileBytes || ec) return refuse(403, "forbidden: file too large");

  std::ifstream in(real, std::ios::binary);
  std::ostringstream body;
  body << in.rdbuf();
  if (!in && !in.eof()) return refuse(500, "cannot read the file");
  HttpResponse r;
  r.content_type = *type;
  r.body = body.str();
  return r;
}

}  // namespace drape::net
