#include "web/web_error_page.h"

#include "plot/plot_text.h"

namespace mocapnoise::server::web {

namespace {

std::string Title(int status) {
  switch (status) {
    case 400:
      return "Bad request";
    case 401:
      return "Not logged in";
    case 403:
      return "Not allowed";
    case 404:
      return "Page not found";
    case 405:
      return "Method not allowed";
    case 413:
      return "Request too large";
    case 421:
      return "Wrong address for this server";
    default:
      return status >= 500 ? "Server error" : "Error";
  }
}

}  // namespace

bool JsonErrors(std::string_view path) {
  return path.starts_with("/api/") || path == "/api" || path == "/login" || path == "/logout";
}

std::string HtmlEscaped(std::string_view text) { return cli::plot::XmlEscaped(text); }

std::string ErrorPage(int status, std::string_view message, bool signed_in) {
  const std::string title = Title(status);
  return "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
         "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>" +
         title + " · mocapnoise</title>\n<link rel=\"stylesheet\" href=\"/assets/app.css\">\n" +
         "<link rel=\"icon\" href=\"/assets/favicon.svg\" type=\"image/svg+xml\">\n</head>\n" +
         "<body>\n<header id=\"top\"><a class=\"brand\" href=\"/\">mocapnoise</a></header>\n" +
         R"(<main id="main" class="error-page" data-status=")" + std::to_string(status) +
         "\">\n<h1>" + title + "</h1>\n<p id=\"error-message\">" + HtmlEscaped(message) +
         " (HTTP " + std::to_string(status) + ")</p>\n" +
         "<p><a href=\"/\">Rooms</a> · <a href=\"/jobs\">Jobs</a>" +
         (signed_in ? "" : " · <a href=\"/login\">Log in</a>") +
         "</p>\n</main>\n</body>\n</html>\n";
}

}  // namespace mocapnoise::server::web
