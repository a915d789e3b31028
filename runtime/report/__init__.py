"""``formation reproduce``: the paper's scenarios run and set beside the paper's claims, with
the sections beyond the paper, written as one report in Markdown and HTML."""
