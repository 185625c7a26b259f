"""Reports: the reproduction of the paper's Tables 2-4 and Figs. 2-5 (:mod:`.paper`)."""
