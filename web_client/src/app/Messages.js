// The message box under the sidebar: notes, warnings and errors, newest first, at most six.

import { ApiError } from '../api/ApiClient.js';

/** The text shown for an error: an API error's message with its code and HTTP status. */
export function errorText( e ) {

	return e instanceof ApiError ? e.message + ( e.code ? '  [' + e.code + ( e.status ? ', HTTP ' + e.status : '' ) + ']' : '' ) : ( e && e.message ) || String( e );

}

export class Messages {

	constructor( box ) {

		this.box = box;

	}

	/** Shows a message of `kind` (info, warn, error); returns its element (to update or remove it). */
	show( text, kind ) {

		const el = document.createElement( 'div' );
		el.className = 'msg ' + kind;
		el.textContent = text;
		this.box.prepend( el );
		while ( this.box.children.length > 6 ) this.box.lastChild.remove();
		return el;

	}

	clear() {

		this.box.textContent = '';

	}

}
