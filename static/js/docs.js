// Swagger UI on /docs: the local bundle, the service's OpenAPI. A signed-in browser's
// "Try it out" sends its session cookie; state-changing calls also need the CSRF header.
"use strict";
function csrfToken() {
  const m = document.cookie.match(/(?:^|;\s*)mv_csrf=([^;]*)/);
  return m ? decodeURIComponent(m[1]) : "";
}
window.ui = SwaggerUIBundle({
  url: "/openapi.json",
  dom_id: "#swagger-ui",
  deepLinking: true,
  presets: [SwaggerUIBundle.presets.apis, SwaggerUIBundle.SwaggerUIStandalonePreset],
  layout: "BaseLayout",
  validatorUrl: null, // the online validator badge: no internet here
  requestInterceptor: (req) => {
    if (!["GET", "HEAD", "OPTIONS"].includes((req.method || "GET").toUpperCase())) {
      req.headers["X-CSRF-Token"] = csrfToken();
    }
    return req;
  },
});
