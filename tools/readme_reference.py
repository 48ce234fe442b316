"""Rewrite the scenario reference in README.md from the schema: python tools/readme_reference.py"""

from pathlib import Path

from etcsim.scenario.reference import reference_markdown

BEGIN, END = "<!-- reference:begin -->", "<!-- reference:end -->"

readme = Path(__file__).resolve().parent.parent / "README.md"
text = readme.read_text()
head, rest = text.split(BEGIN)
_, tail = rest.split(END)
readme.write_text(f"{head}{BEGIN}\n{reference_markdown()}{END}{tail}")
print(f"updated {readme}")
