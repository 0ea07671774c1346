"""Render the top of a folder's report.html to a PNG: `python bench/page_screenshot.py DIR OUT.png`.

Needs weasyprint (HTML → PDF) and pypdfium2 (PDF → image), which are not dependencies of
bipedctl: `pip install weasyprint pypdfium2`. Used for results/design-page.png."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path


def main(folder: Path, out: Path, pages: int = 2) -> None:
    import pypdfium2 as pdfium
    import weasyprint
    from PIL import Image

    with tempfile.TemporaryDirectory() as tmp:
        pdf_path = Path(tmp) / "page.pdf"
        weasyprint.HTML(filename=str(folder / "report.html")).write_pdf(pdf_path)
        pdf = pdfium.PdfDocument(str(pdf_path))
        shots = [pdf[k].render(scale=1.4).to_pil() for k in range(min(pages, len(pdf)))]
    sheet = Image.new("RGB", (sum(s.width for s in shots), max(s.height for s in shots)), "white")
    x = 0
    for s in shots:
        sheet.paste(s, (x, 0))
        x += s.width
    sheet.save(out)
    print(f"wrote {out} ({sheet.width}×{sheet.height}) from {folder / 'report.html'}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
