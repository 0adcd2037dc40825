// The token modal: asked for when a request that changes state is answered 401. Requests
// that meet the 401 while the modal is open wait for the same answer.
let pending = null;

export function askToken(previousError) {
  if (pending) return pending;
  const modal = document.getElementById('token-modal');
  const form = document.getElementById('token-form');
  const input = document.getElementById('token-input');
  const cancel = document.getElementById('token-cancel');
  const errorBox = document.getElementById('token-error');
  if (previousError) {
    errorBox.textContent = `${previousError.status} ${previousError.code}: ${previousError.message}`;
    errorBox.hidden = false;
  } else {
    errorBox.hidden = true;
    errorBox.textContent = '';
  }
  input.value = '';
  modal.hidden = false;
  input.focus();
  pending = new Promise((resolve) => {
    const finish = (value) => {
      form.removeEventListener('submit', onSubmit);
      cancel.removeEventListener('click', onCancel);
      document.removeEventListener('keydown', onKey);
      modal.hidden = true;
      pending = null;
      resolve(value);
    };
    const onSubmit = (ev) => {
      ev.preventDefault();
      const value = input.value.trim();
      if (value) finish(value);
      else input.focus();
    };
    const onCancel = () => finish(null);
    const onKey = (ev) => {
      if (ev.key === 'Escape') finish(null);
    };
    form.addEventListener('submit', onSubmit);
    cancel.addEventListener('click', onCancel);
    document.addEventListener('keydown', onKey);
  });
  return pending;
}
