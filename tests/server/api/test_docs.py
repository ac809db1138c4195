"""/docs: Swagger UI from the dispatcher's own files, working under its CSP in Chromium."""

from __future__ import annotations

import base64
import hashlib
import re
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from server_kit import DatabaseTarget, running
from swagger_ui_bundle import swagger_ui_path

from cli.bench.browser_pages import CHROMIUM, CHROMIUM_ARGS
from protocol.hospital_map import HospitalMap


async def test_docs_load_nothing_from_other_hosts(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(sqlite_only, ward) as kit:
        page = await kit.http.get("/docs")
        assert page.status_code == 200
        urls = re.findall(r'(?:src|href)="([^"]+)"', page.text)
        assert sorted(urls) == [
            "/docs/assets/favicon-32x32.png",
            "/docs/assets/swagger-ui-bundle.js",
            "/docs/assets/swagger-ui.css",
        ]
        assert "validatorUrl" in page.text and "https://" not in page.text
        for url, kind in zip(
            sorted(urls), ("image/png", "text/javascript", "text/css"), strict=True
        ):
            asset = await kit.http.get(url)
            assert asset.status_code == 200 and asset.headers["content-type"].startswith(kind)
            assert (
                asset.content == (Path(str(swagger_ui_path)) / url.rsplit("/", 1)[1]).read_bytes()
            )
        other = await kit.http.get("/docs/assets/index.html")
        assert other.status_code == 404
        assert other.json()["message"] == "no docs asset 'index.html'"
        (inline,) = re.findall(r"<script>(.*?)</script>", page.text, re.DOTALL)
        digest = base64.b64encode(hashlib.sha256(inline.encode()).digest()).decode()
        csp = page.headers["content-security-policy"]
        assert f"script-src 'self' 'sha256-{digest}';" in csp
        assert "unsafe-inline" not in csp and "frame-ancestors 'none'" in csp


@pytest.mark.browser
@pytest.mark.skipif(not CHROMIUM.exists(), reason=f"{CHROMIUM} is not installed")
async def test_docs_render_every_operation_under_the_csp_in_chromium(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    from playwright.async_api import async_playwright

    async with running(sqlite_only, ward) as kit, async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = await browser.new_page()
            console: list[str] = []
            hosts: set[str] = set()
            page.on("console", lambda m: console.append(m.text))
            page.on("request", lambda r: hosts.add(urlsplit(r.url).netloc))
            await page.goto(f"{kit.url}/docs")
            await page.wait_for_selector(".opblock", timeout=20_000)
            operations = await page.locator(".opblock").count()
            title = await page.locator(".info .title").inner_text()
            schema = (await kit.http.get("/openapi.json")).json()
        finally:
            await browser.close()
    methods = {"get", "post", "put", "patch", "delete"}
    declared = sum(1 for ops in schema["paths"].values() for m in ops if m in methods)
    assert operations == declared == 31  # every operation the schema declares is drawn
    assert title.startswith("TowFleet dispatcher")
    assert [m for m in console if "Content Security Policy" in m] == []
    assert hosts == {f"127.0.0.1:{kit.port}"}
