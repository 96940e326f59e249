#pragma once
// How the web interface answers an error: the JSON {"error": message} to scripts (every
// /api/ path, POST /login and /logout) and an HTML page to a browser (any other path), so that
// a mistyped address shows a page with the way back rather than raw JSON.

#include <string>
#include <string_view>

namespace mocapnoise::server::web {

// True for the paths whose errors are JSON.
bool JsonErrors(std::string_view path);

// `text` with & < > " ' as character references (HTML 5 §13.1.2.6): the SVG writer's
// escaping (cli::plot::XmlEscaped), whose &apos; HTML 5 knows too.
std::string HtmlEscaped(std::string_view text);

// A whole page (the pages' style, no script: the CSP allows none inline) saying what went
// wrong with the status, `message` escaped, and links to the rooms and jobs pages; a link to
// the login only for a caller who is not logged in (`signed_in` false).
std::string ErrorPage(int status, std::string_view message, bool signed_in);

}  // namespace mocapnoise::server::web
