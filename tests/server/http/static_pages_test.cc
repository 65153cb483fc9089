// server/http/static_pages: `/` and `/jobs/ID` are the two HTML shells (one
// template, assets/page.html.in, with each page's <main>), the
// scripts and style are under /static/ (no HTML there, no sub-folders), and
// an asset revalidates by its ETag (304 without a body).
#include "server/http/static_pages.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::http {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

HttpResponse Page(const std::string& path, const std::string& if_none_match = "") {
  HttpRequest req;
  req.method = "GET";
  req.path = path;
  req.if_none_match = if_none_match;
  return StaticPage(req);
}

TEST(StaticPage, TheJobListAndTheJobPageAreTheirShells) {
  for (const char* path : {"/", "/index.html"}) {
    const HttpResponse r = Page(path);
    EXPECT_EQ(r.status, 200) << path;
    EXPECT_EQ(r.content_type, "text/html; charset=utf-8");
    EXPECT_THAT(r.body, HasSubstr("<title>crirl jobs</title>")) << path;
  }
  const HttpResponse job = Page("/jobs/job-0123456789abcdef");
  EXPECT_EQ(job.status, 200);
  EXPECT_THAT(job.body, HasSubstr("<script src=\"/static/job.js\" defer></script>"));
}

// Both pages are written from one shell (assets/page.html.in): each has its
// own title, subtitle and script, and the shell's head and sign-in form.
TEST(StaticPage, BothPagesShareTheShellWithTheirOwnTitleAndScript) {
  const HttpResponse list = Page("/");
  const HttpResponse job = Page("/jobs/job-0123456789abcdef");
  ASSERT_EQ(list.status, 200);
  ASSERT_EQ(job.status, 200);
  EXPECT_THAT(list.body, StartsWith("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n"));
  EXPECT_THAT(job.body, StartsWith("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n"));
  EXPECT_THAT(job.body, HasSubstr("<title>crirl job</title>"));
  EXPECT_THAT(list.body, HasSubstr("<span class=\"sub\">CR-IRL jobs</span>"));
  EXPECT_THAT(job.body, HasSubstr("<span class=\"sub\">job</span>"));
  EXPECT_THAT(list.body, HasSubstr("<script src=\"/static/index.js\" defer></script>"));
  for (const HttpResponse* page : {&list, &job}) {
    EXPECT_THAT(page->body, HasSubstr("<script src=\"/static/common.js\" defer></script>"));
    EXPECT_THAT(page->body, HasSubstr("<form id=\"login\" class=\"login\" hidden>"));
    EXPECT_THAT(page->body, HasSubstr("<main id=\"content\">\n  <"));
    EXPECT_THAT(page->body, testing::EndsWith("</main>\n</body>\n</html>\n"));
    EXPECT_THAT(page->body, testing::Not(HasSubstr("@PAGE_")));
  }
  EXPECT_THAT(list.body, HasSubstr("<table id=\"jobs\">"));
  EXPECT_THAT(job.body, HasSubstr("<table id=\"events\">"));
}

TEST(StaticPage, ScriptsAndStyleComeFromStatic) {
  const HttpResponse js = Page("/static/job.js");
  EXPECT_EQ(js.status, 200);
  EXPECT_EQ(js.content_type, "text/javascript; charset=utf-8");
  EXPECT_FALSE(js.body.empty());
  EXPECT_EQ(Page("/static/app.css").content_type, "text/css; charset=utf-8");
}

TEST(StaticPage, AnythingElseIsNotFound) {
  for (const char* path : {"/jobs/", "/jobs/a/b", "/static/index.html", "/static/x/job.js",
                           "/static/../index.html", "/static/missing.js", "/api"}) {
    const HttpResponse r = Page(path);
    EXPECT_EQ(r.status, 404) << path;
    EXPECT_EQ(r.body, "not found\n") << path;
  }
}

TEST(StaticPage, AnUnchangedAssetIsNotModified) {
  const HttpResponse first = Page("/static/common.js");
  ASSERT_EQ(first.status, 200);
  EXPECT_EQ(first.cache, "no-cache");
  std::string etag;
  for (const auto& [name, value] : first.headers) {
    if (name == "ETag") etag = value;
  }
  ASSERT_THAT(etag, StartsWith("\""));
  const HttpResponse again = Page("/static/common.js", etag);
  EXPECT_EQ(again.status, 304);
  EXPECT_TRUE(again.body.empty());
  EXPECT_EQ(Page("/static/common.js", "\"other\"").status, 200);
}

}  // namespace
}  // namespace crirl::http
