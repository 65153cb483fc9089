// The web view's pages: `/` (the job list and datasets), `/jobs/ID` (one
// job), and their scripts and style under /static/. The HTML shells carry
// no data (so they load without a token; the scripts ask the JSON API with
// the tab's token), and every response has the strict CSP of
// http_response.h: the scripts are files, never inline.
#ifndef CRIRL_SERVER_HTTP_STATIC_PAGES_H_
#define CRIRL_SERVER_HTTP_STATIC_PAGES_H_

#include "server/http/http_response.h"

namespace crirl::http {

// The page, script or style sheet at request.path (404 otherwise).
HttpResponse StaticPage(const HttpRequest& request);

}  // namespace crirl::http

#endif  // CRIRL_SERVER_HTTP_STATIC_PAGES_H_
