"""The paper's record: its simulation study (section 4) reproduced, one module per
figure (5-10), the claims C1-C4 decided from the runs, the study's report, the claims on
the fidelity ladder, and the searches that calibrated and retuned its gains
(:mod:`hydroknee.paper.search`). It builds on the reusable analyses of
:mod:`hydroknee.experiments`, which know nothing of it."""
