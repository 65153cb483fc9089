// The web view's files (server/http/assets/: the HTML shells, written at
// configure time from the one template page.html.in and each page's
// NAME.main.html; their scripts and the style sheet), compiled into the
// binary by embed_assets.cmake. The HTML carries no data: the scripts fetch it from
// the JSON API with the tab's token.
#ifndef CRIRL_SERVER_HTTP_STATIC_ASSETS_H_
#define CRIRL_SERVER_HTTP_STATIC_ASSETS_H_

#include <cstddef>
#include <string_view>
#include <vector>

namespace crirl::http {

struct StaticAsset {
  const char* name;          // file name, e.g. "job.js"
  const char* content_type;  // by extension
  const char* data;
  size_t size;
  std::string_view bytes() const { return {data, size}; }
};

// Every file of server/http/assets/, by name.
const std::vector<StaticAsset>& StaticAssets();

// The asset called `name`, or null.
const StaticAsset* FindStaticAsset(std::string_view name);

}  // namespace crirl::http

#endif  // CRIRL_SERVER_HTTP_STATIC_ASSETS_H_
