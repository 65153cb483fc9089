#include "server/http/static_pages.h"

#include <string>
#include <string_view>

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

HttpResponse Send(const StaticAsset& asset) {
  HttpResponse r = Body(200, asset.content_type, std::string(asset.bytes()));
  r.cache = "no-cache";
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
  return Send(*asset);
}

}  // namespace crirl::http
