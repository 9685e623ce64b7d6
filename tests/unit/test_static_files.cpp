// Serving the viewer's files: every way out of the web root is refused.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "static_files.hpp"

namespace drape {
namespace {

namespace fs = std::filesystem;

class StaticFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    m_dir = fs::temp_directory_path() / ("drape_static_" + std::to_string(::getpid()));
    fs::create_directories(m_dir / "root" / "js");
    std::ofstream(m_dir / "root" / "index.html") << "<html>drape</html>";
    std::ofstream(m_dir / "root" / "js" / "app.js") << "export {};";
    std::ofstream(m_dir / "root" / "notes.exe") << "MZ";
    std::ofstream(m_dir / "secret.txt") << "TOP-SECRET";
    fs::create_symlink(m_dir / "secret.txt", m_dir / "root" / "link.txt");
  }
  void TearDown() override { fs::remove_all(m_dir); }
  net::HttpResponse get(const std::string& target) { return net::serve_static((m_dir / "root").string(), target); }
  fs::path m_dir;
};

TEST_F(StaticFiles, ServesKnownFilesWithTheirTypes) {
  net::HttpResponse r = get("/");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "<html>drape</html>");
  EXPECT_EQ(r.content_type, "text/html; charset=utf-8");
  r = get("/js/app.js?v=3");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(get("/js/").status, 404);  // no index.html there
  EXPECT_EQ(get("/missing.js").status, 404);
  EXPECT_EQ(get("/%69ndex.html").status, 200);  // percent-encoded 'i'
}

TEST_F(StaticFiles, RefusesTraversalInEveryEncoding) {
  for (const char* target :
       {"/../secret.txt", "/js/../../secret.txt", "/%2e%2e/secret.txt", "/%2E%2E%2Fsecret.txt",
        "/js/%2e%2e/%2e%2e/secret.txt", "/..%2fsecret.txt", "/..\\secret.txt", "/js/..%5c..%5csecret.txt",
        "//etc/passwd.txt", "/./index.html", "/index.html%00.js", "/%zz.html", "/%2", "secret.txt"}) {
    const net::HttpResponse r = get(target);
    EXPECT_EQ(r.status, 400) << target;
    EXPECT_EQ(r.body.find("TOP-SECRET"), std::string::npos) << target;
  }
}

TEST_F(StaticFiles, RefusesUnknownTypesAndLinksOutOfTheRoot) {
  EXPECT_EQ(get("/notes.exe").status, 403);
  EXPECT_EQ(get("/link.txt").status, 403);
  EXPECT_EQ(get("/link.txt").body.find("TOP-SECRET"), std::string::npos);
  EXPECT_EQ(net::serve_static((m_dir / "nowhere").string(), "/index.html").status, 404);
}

TEST(PercentDecode, DecodesAndRejectsMalformedEscapes) {
  EXPECT_EQ(net::percent_decode("a%20b%2Fc"), std::optional<std::string>("a b/c"));
  EXPECT_FALSE(net::percent_decode("%"));
  EXPECT_FALSE(net::percent_decode("%4"));
  EXPECT_FALSE(net::percent_decode("%g0"));
}

}  // namespace
}  // namespace drape
