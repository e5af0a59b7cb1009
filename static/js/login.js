// The sign-in page: drop the key of a sign-in link (/login?key=…) from the address bar and
// the browser's history at once. The page keeps it in its form, which sends it in a POST
// body, never in a URL.
if (window.location.search) {
  window.history.replaceState(null, "", window.location.pathname);
}
