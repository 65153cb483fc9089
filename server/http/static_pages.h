// The web view's pages: `/` (the job list and datasets), `/jobs/ID` (one
// job), and their scripts and style under /static/. The HTML shells carry
// no data (so they load without a token; the scripts ask the JSON API with
// the tab's token), and every response has the strict CSP of
// http_response.h: the scripts are files, never inline.
#ifndef CRIRL_SERVER_HTTP_STATIC_PAGES_H_
#define CRIRL_SERVER_HTTP_STATIC_PAGES_H_

#include <CivetServer.h>

namespace crirl::http {

class StaticPages : public CivetHandler {
 public:
  bool handleGet(CivetServer* server, mg_connection* conn) override;
};

}  // namespace crirl::http

#endif  // CRIRL_SERVER_HTTP_STATIC_PAGES_H_
