"""The fair tuning: every controller, a user's law included, tuned by the same optimiser,
budget, objective and constraints (:mod:`~hydroknee.experiments.tuning.fair`), the
``hydroknee tune`` command's search and its record (:mod:`~hydroknee.experiments.tuning.tune`,
:mod:`~hydroknee.experiments.tuning.tune_report`), with the search boxes
(:mod:`~hydroknee.experiments.tuning.boxes`) and the plumbing every search shares
(:mod:`~hydroknee.experiments.tuning.plumbing`)."""
