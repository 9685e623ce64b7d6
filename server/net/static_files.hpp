#pragma once
// Serving the viewer's files: a request path is turned into a file under the web root, or
// refused. The path is percent-decoded once, split on '/', and any segment that is empty,
// "." or ".." (or holds a NUL or a backslash) is refused before the file system is touched;
// the file found must still lie under the root once symbolic links are resolved, and only
// known file types are served.

#include <optional>
#include <string>

namespace drape::net {

struct HttpResponse {
  int status = 200;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
};

// The percent-decoding of s, or nothing if an escape is malformed.
std::optional<std::string> percent_decode(const std::string& s);

// The MIME type of a file name's extension, or nothing for a type that is not served.
std::optional<std::string> content_type_for(const std::string& file_name);

// Answers GET `target` (path and optional query) from the files under root.
HttpResponse serve_static(const std::string& root, const std::string& target);

}  // namespace drape::net
