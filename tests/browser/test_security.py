"""The browser side of security: sign-in and sign-out, the page under its CSP, the API docs
offline, and the audit shown in the History and Snapshots views."""

from __future__ import annotations

from urllib.parse import urlparse

from playwright.sync_api import expect

from .conftest import sign_in, watch_errors

#: How long a page may take to land on its next URL, ms (Playwright's navigation default)
NAVIGATION_MS = 30_000

# collects every CSP violation the page reports, from before its first script runs
CSP_WATCH = """
window.__csp = [];
document.addEventListener("securitypolicyviolation",
  (e) => window.__csp.push(`${e.violatedDirective} ${e.blockedURI}`));
"""
LOCAL = {"127.0.0.1", "localhost"}
# ReDoc's footer links its logo from its CDN, hard-coded: the CSP (img-src 'self') stops it
# before any request leaves, and ReDoc hides the image when it fails. The one violation
# the docs are allowed, named exactly.
REDOC_LOGO = "https://cdn.redoc.ly/redoc/logo-mini.svg"


def _context(browser, offline: bool = False):
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    context.add_init_script(CSP_WATCH)
    blocked: list[str] = []
    if offline:  # the network is gone: anything not on this machine is aborted

        def route(r):
            if urlparse(r.request.url).hostname in LOCAL:
                r.continue_()
            else:
                blocked.append(r.request.url)
                r.abort()

        context.route("**/*", route)
    return context, blocked


def test_every_view_works_under_the_csp(browser, server, admin_key, machine):
    """Plotly charts, the mode animation, dialogs: no violation of the CSP (no inline
    script, no eval), and no console error."""
    context, _ = _context(browser)
    pg = context.new_page()
    errors = watch_errors(pg)
    sign_in(pg, server, admin_key)
    pg.goto(f"{server}/?machine={machine['id']}")
    pg.wait_for_selector("#bodies tbody tr")
    charts = {
        "fleet": None,
        "modes": "frequency-chart",
        "response": None,
        "operating": "op-campbell",
        "snapshots": None,
        "condition": None,
        "history": None,
    }
    for view, chart in charts.items():
        pg.click(f"nav [data-view={view}]")
        expect(pg.locator(f"#view-{view}")).to_be_visible()
        if chart:
            pg.wait_for_function(
                f"() => (document.getElementById('{chart}')?.data || []).length > 0", timeout=30_000
            )
        expect(pg.locator("#busy")).to_be_hidden(timeout=30_000)
    pg.click("#new-machine")  # a dialog
    expect(pg.locator("#dialog")).to_be_visible()
    pg.click("#dialog-cancel")
    assert pg.evaluate("window.__csp") == []
    assert errors == []
    # Plotly drew its SVG under this policy (script-src 'self', no 'unsafe-eval')
    assert pg.locator("#frequency-chart .main-svg").count() > 0
    assert pg.locator("#op-campbell .main-svg").count() > 0
    context.close()


def test_api_docs_work_with_the_network_blocked(browser, server, admin_key):
    context, blocked = _context(browser, offline=True)
    pg = context.new_page()
    errors = watch_errors(pg)
    pg.goto(f"{server}/docs")
    pg.wait_for_selector(".opblock", timeout=30_000)
    assert pg.locator(".opblock").count() >= 36
    expect(pg.locator(".opblock-summary-path", has_text="/api/machines/{machine_id}").first
           ).to_be_visible()  # fmt: skip
    expect(pg.locator(".btn.authorize")).to_be_visible()  # the bearer scheme is offered
    pg.goto(f"{server}/redoc")
    expect(pg.get_by_text("List machines").first).to_be_attached(timeout=30_000)
    expect(pg.locator("h1", has_text="Machine vibration")).to_be_visible()
    assert pg.evaluate("window.__csp") in ([], [f"img-src {REDOC_LOGO}"])
    assert blocked == []  # nothing tried the network
    assert [e for e in errors if REDOC_LOGO not in e] == []
    context.close()


def test_docs_try_it_out_from_a_signed_in_browser(browser, server, admin_key):
    """Swagger UI's calls carry the session cookie, and the CSRF header on a POST."""
    context, _ = _context(browser)
    pg = context.new_page()
    sign_in(pg, server, admin_key)
    pg.goto(f"{server}/docs#/analysis/modal_api_analysis_modal_post")
    block = pg.locator("#operations-analysis-modal_api_analysis_modal_post")
    block.get_by_role("button", name="Try it out").click()
    with pg.expect_response(lambda r: r.url.endswith("/api/analysis/modal")) as answer:
        block.get_by_role("button", name="Execute").click()
    assert answer.value.status == 200, answer.value.text()
    assert answer.value.request.header_value("x-csrf-token")
    context.close()


def test_signing_in_with_the_form_and_out(browser, server, admin_key):
    context, _ = _context(browser)
    pg = context.new_page()
    errors = watch_errors(pg)
    # not signed in: the page's first API call sends it to /login. That navigation may
    # abort the first one's load, which wait_for_url reports as an error: poll the URL
    pg.goto(f"{server}/", wait_until="commit")
    expect(pg).to_have_url(f"{server}/login", timeout=NAVIGATION_MS)
    pg.get_by_label("API key").fill(admin_key)
    with pg.expect_navigation(url=f"{server}/"):
        pg.get_by_role("button", name="Sign in").click()
    expect(pg.locator("#whoami")).to_have_text("browser tests (admin)")
    pg.wait_for_selector("#fleet tbody tr")  # the landing page: the fleet
    cookies = {c["name"]: c for c in context.cookies()}
    assert cookies["mv_session"]["httpOnly"] and cookies["mv_session"]["sameSite"] == "Strict"
    assert pg.evaluate("document.cookie").count("mv_session") == 0  # invisible to scripts
    pg.click("#sign-out")
    expect(pg).to_have_url(f"{server}/login", timeout=NAVIGATION_MS)
    pg.goto(f"{server}/", wait_until="commit")
    expect(pg).to_have_url(f"{server}/login", timeout=NAVIGATION_MS)
    pg.get_by_label("API key").fill("mvk_wrong")
    pg.get_by_role("button", name="Sign in").click()
    expect(pg.locator("#login-error")).to_be_visible()
    assert pg.evaluate("window.__csp") == []
    # the 401s of the signed-out page are what sent it to /login
    assert all("401" in e for e in errors), errors
    context.close()


def test_a_sign_in_link_asks_first_and_leaves_no_key_in_the_history(browser, server, admin_key):
    """The printed link's page names the holder and signs in only on its button; the key
    leaves the address bar and the history at once (login.js, no inline script)."""
    context, _ = _context(browser)
    pg = context.new_page()
    errors = watch_errors(pg)
    pg.goto(f"{server}/login?key={admin_key}")
    expect(pg.locator("#login-holder")).to_have_text("browser tests")
    expect(pg.locator("#login-role")).to_have_text("admin")
    pg.wait_for_function("() => window.location.search === ''")
    assert pg.url == f"{server}/login" and admin_key not in pg.evaluate("window.location.href")
    assert [c["name"] for c in context.cookies()] == []  # nothing signed in yet
    with pg.expect_navigation(url=f"{server}/"):
        pg.get_by_role("button", name="Sign in").click()
    expect(pg.locator("#whoami")).to_have_text("browser tests (admin)")
    pg.go_back()
    pg.wait_for_url(f"{server}/login")  # the history holds /login, not the key
    assert pg.evaluate("window.__csp") == [] and errors == []
    context.close()


ATTACK = """<!doctype html><title>prize</title><form method="post" action="{url}">
<input name="key" value="{key}"><button>Claim your prize</button></form>"""


def test_a_cross_site_form_cannot_sign_a_browser_in(browser, server, admin_key):
    """Login CSRF: a page of another site posting the attacker's key to /login is refused
    (403: its Origin is not the service's), and a link to /login?key= signs nothing in."""
    context, _ = _context(browser)
    page = ATTACK.format(url=f"{server}/login", key=admin_key)
    context.route(
        "http://attacker.example/**", lambda r: r.fulfill(body=page, content_type="text/html")
    )
    pg = context.new_page()
    pg.goto("http://attacker.example/prize")
    with pg.expect_response(f"{server}/login") as answer:
        pg.get_by_role("button", name="Claim your prize").click()
    assert answer.value.status == 403
    assert "sign-in page" in answer.value.json()["message"]
    pg.goto(f"{server}/login?key={admin_key}", referer="http://attacker.example/")
    expect(pg.get_by_role("button", name="Sign in")).to_be_visible()
    assert not [c for c in context.cookies() if c["name"] == "mv_session"]
    context.close()


def test_history_and_snapshots_show_who_made_them(page, server, machine, api):
    page.get_by_label("body 1 mass, kg").fill("395")
    page.click("#save")
    expect(page.locator("#machine-meta")).to_have_text("revision 2")
    me = api.get(f"{server}/api/whoami").json()
    page.click("nav [data-view=history]")
    rows = page.locator("#revisions tbody tr")
    expect(rows).to_have_count(2)
    # newest first: the browser's edit, then the test's own POST with the key
    expect(rows.nth(0)).to_contain_text(f"browser tests (key {me['key_id']}, browser)")
    expect(rows.nth(1)).to_contain_text(f"browser tests (key {me['key_id']})")
    page.click("nav [data-view=snapshots]")
    page.fill("#snap-label", "audited")
    page.click("#snap-create")
    row = page.locator("#snap-list tbody tr", has_text="audited")
    expect(row).to_contain_text("(key")
    row.get_by_role("button", name="Open").click()
    expect(page.locator("#snap-detail .audit")).to_contain_text("Stored by browser tests")
