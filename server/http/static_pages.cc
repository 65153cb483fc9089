#include "server/http/static_pages.h"

#include <string>
#include <functional>
#include <string_view>

#include "absl/strings/str_cat.h"

#include "server/http/http_response.h"
#include "server/http/static_assets.h"

namespace crirl::http {

const StaticAsset* FindStaticAsset(std::string_view name) {
  for (const StaticAsset& asset : StaticAssets()) {
    if (name == asset.name) return &asset;
  }
  return nullptr;
}

namespace {

// The asset's validator: a hash of its bytes, so a browser revalidates
// (no-cache) and gets a body-less 304 until the server's assets change.
std::string ETagOf(const StaticAsset& asset) {
  return absl::StrCat("\"", absl::Hex(std::hash<std::string_view>{}(asset.bytes())), "\"");
}

HttpResponse Send(const StaticAsset& asset, const std::string& if_none_match) {
  const std::string etag = ETagOf(asset);
  HttpResponse r = if_none_match == etag ? Body(304, asset.content_type, "")
                                         : Body(200, asset.content_type, std::string(asset.bytes()));
  r.cache = "no-cache";
  r.headers.emplace_back("ETag", etag);
  return r;
}

}  // namespace

HttpResponse StaticPage(const HttpRequest& request) {
  const std::string_view path = request.path;
  const StaticAsset* asset = nullptr;
  if (path == "/" || path == "/index.html") {
    asset = FindStaticAsset("index.html");
  } else if (path.starts_with("/jobs/") && path.size() > 6 &&
             path.find('/', 6) == std::string_view::npos) {
    // The job id is read from the location by job.js.
    asset = FindStaticAsset("job.html");
  } else if (path.starts_with("/static/")) {
    const std::string_view name = path.substr(8);
    if (name.find('/') == std::string_view::npos && !name.ends_with(".html")) {
      asset = FindStaticAsset(name);
    }
  }
  if (asset == nullptr) return Body(404, "text/plain; charset=utf-8", "not found\n");
  return Send(*asset, request.if_none_match);
}

}  // namespace crirl::http
