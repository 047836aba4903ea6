"""Robot-side modules of paper §IV-E: coexistence (task queues, APF, push) and cooperation (admittance)."""
