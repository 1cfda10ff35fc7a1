"""Pictures for people: contact sheets now; rerun recordings and plots as later layers add them."""
