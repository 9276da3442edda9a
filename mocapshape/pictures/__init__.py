"""Pictures: skeleton renders, GIFs and contact sheets (:mod:`.render`) and plots (:mod:`.plots`). The only package
that imports matplotlib and Pillow.
"""
