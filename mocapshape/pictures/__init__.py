"""Pictures: skeleton renders, GIFs and contact sheets (:mod:`.render`), with their camera (:mod:`.camera`) and
drawing (:mod:`.scene`), and plots (:mod:`.plots`). The only package that imports matplotlib and Pillow.
"""
