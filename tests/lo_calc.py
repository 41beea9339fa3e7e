"""Recalculate a workbook in LibreOffice Calc (headless, through UNO) and read cells back.

Run with the Python that has LibreOffice's ``uno`` module (Debian: /usr/bin/python3 with
python3-uno), not the project's virtualenv:

    /usr/bin/python3 tests/lo_calc.py WORKBOOK.xlsx REQUEST.json

REQUEST: ``{"set": [[sheet, cell, value], ...], "get": [[sheet, cell], ...]}``.  Prints
``{"cells": [{"value": float, "text": str, "error": int}, ...]}`` (UNO's double, so no digits are
lost to a file format).  External links (WEBSERVICE) are allowed: the profile is fresh, the
workbook's folder is a trusted location, and the document is loaded with full link update.
"""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import uno
from com.sun.star.beans import PropertyValue
from com.sun.star.connection import NoConnectException
from com.sun.star.lang import DisposedException

FULL_UPDATE = 3  # com.sun.star.document.UpdateDocMode.FULL_UPDATE


def _pv(name, value):
    p = PropertyValue()
    p.Name, p.Value = name, value
    return p


def _profile(root: Path, trusted: Path) -> str:
    user = root / "user"
    user.mkdir(parents=True)
    (user / "registrymodifications.xcu").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<oor:items xmlns:oor="http://openoffice.org/2001/registry" '
        'xmlns:xs="http://www.w3.org/2001/XMLSchema" '
        'xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">\n'
        '<item oor:path="/org.openoffice.Office.Calc/Content/Update">'
        '<prop oor:name="Link" oor:op="fuse"><value>0</value></prop></item>\n'
        '<item oor:path="/org.openoffice.Office.Common/Security/Scripting">'
        '<prop oor:name="SecureURL" oor:op="fuse"><value><it>'
        f'{uno.systemPathToFileUrl(str(trusted))}</it></value></prop></item>\n'
        '</oor:items>\n')
    return uno.systemPathToFileUrl(str(root))


def main() -> None:
    book = Path(sys.argv[1]).resolve()
    req = json.loads(Path(sys.argv[2]).read_text())
    with tempfile.TemporaryDirectory(prefix="dray-lo-") as tmp:
        pipe = f"dray_lo_{os.getpid()}"
        proc = subprocess.Popen(
            ["soffice", "--headless", "--invisible", "--norestore", "--nologo",
             f"-env:UserInstallation={_profile(Path(tmp) / 'profile', book.parent)}",
             f"--accept=pipe,name={pipe};urp;"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        desktop = None
        try:
            local = uno.getComponentContext()
            resolver = local.ServiceManager.createInstanceWithContext(
                "com.sun.star.bridge.UnoUrlResolver", local)
            deadline = time.time() + 60
            while True:
                try:
                    ctx = resolver.resolve(f"uno:pipe,name={pipe};urp;"
                                           "StarOffice.ComponentContext")
                    break
                except NoConnectException:  # not listening on the pipe yet
                    if time.time() > deadline or proc.poll() is not None:
                        raise SystemExit("LibreOffice did not start") from None
                    time.sleep(0.2)
            desktop = ctx.ServiceManager.createInstanceWithContext("com.sun.star.frame.Desktop",
                                                                   ctx)
            doc = desktop.loadComponentFromURL(uno.systemPathToFileUrl(str(book)), "_blank", 0,
                                               (_pv("Hidden", True),
                                                _pv("UpdateDocMode", FULL_UPDATE)))
            sheets = doc.Sheets
            for sheet, cell, value in req.get("set", []):
                c = sheets.getByName(sheet).getCellRangeByName(cell)
                if isinstance(value, str):
                    c.setString(value)
                else:
                    c.setValue(float(value))
            doc.calculateAll()
            out = []
            for sheet, cell in req.get("get", []):
                c = sheets.getByName(sheet).getCellRangeByName(cell)
                out.append({"value": c.getValue(), "text": c.getString(), "error": c.getError()})
            doc.close(True)
            print(json.dumps({"cells": out}))
        finally:
            try:
                if desktop is not None:
                    desktop.terminate()
            except DisposedException:  # the office quit before answering the call
                pass
            finally:
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()


if __name__ == "__main__":
    main()
